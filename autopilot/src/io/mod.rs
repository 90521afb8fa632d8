//! The tokio shell: UDP links to the plant and ground stations, telemetry streams.
