//! What the vehicle tells its ground stations, in the core's terms: one severity type and one
//! text type for the vehicle, the commander and the protocol state machines. `io/` turns them into
//! MAV_SEVERITY and STATUSTEXT (and drops what a flood would make too many).

/// How urgent a notice is: MAVLink's MAV_SEVERITY levels, most urgent first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    /// The system is unusable.
    Emergency,
    /// Act now (a failsafe the operator must see).
    Alert,
    /// A failure that changes the flight (link lost, geofence breached).
    Critical,
    /// A request failed (a refused upload, a command that could not run).
    Error,
    /// Something went wrong but the vehicle carries on (a refusal, a fallback).
    Warning,
    /// Normal but significant (a link regained, signing switched).
    Notice,
    /// Normal operation (mode changes, armed, home set).
    Info,
    /// For developers.
    Debug,
}

/// A line of text for the ground stations (a STATUSTEXT on the wire).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Notice {
    /// How urgent.
    pub severity: Severity,
    /// What to say (the wire cuts it at 50 characters per chunk; `io/` chunks longer ones).
    pub text: String,
}

impl Notice {
    /// A notice of `severity`.
    pub fn new(severity: Severity, text: impl Into<String>) -> Self {
        Notice {
            severity,
            text: text.into(),
        }
    }
}
