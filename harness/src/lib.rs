//! Process harness and a small MAVLink ground-station client.
