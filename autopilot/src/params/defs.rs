//! Every parameter, declared once. Names carry the PX4-style module prefix and are at most 16
//! characters (the MAVLink `param_id` limit). `MIS_TAKEOFF_ALT`, `RTL_RETURN_ALT` and
//! `MPC_XY_CRUISE` keep their PX4 names because MAVSDK reads and writes them.

use super::{Mutability::*, ParamDef, ParamKind::*};

/// The table. Order is the MAVLink `param_index`.
pub const DEFS: &[ParamDef] = &[
    // Controller structure (setup-only: they rebuild the QPs).
    ParamDef { name: "MPC_CONTROLLER", kind: Int, default: 0.0, min: 0.0, max: 1.0, unit: "", mutability: Runtime,
        doc: "Position controller: 0 linear MPC cascade, 1 nonlinear MPC (switchable in flight, bumpless; falls back to the cascade on a failed solve)" },
    ParamDef { name: "MPC_TS", kind: Real, default: 0.1, min: 0.01, max: 0.5, unit: "s", mutability: SetupOnly,
        doc: "Control period Ts (rounded to a multiple of the plant period)" },
    ParamDef { name: "MPC_N", kind: Int, default: 50.0, min: 1.0, max: 200.0, unit: "", mutability: SetupOnly,
        doc: "Horizon N, counted as input moves" },
    ParamDef { name: "MPC_SOLVE_FRAC", kind: Real, default: 0.0, min: 0.0, max: 10.0, unit: "", mutability: SetupOnly,
        doc: "Wall-clock limit of each QP solve as a fraction of MPC_TS (an overlong solve becomes a counted fallback); 0 (default) = no limit, iteration caps only: in lockstep and paced real time the plant waits for the controller, so a limit would only make a flight depend on the machine's load; set it to emulate an on-board real-time budget" },
    // Weights: Q diagonal per subsystem state (x/y: omega, angle, velocity, position; z/yaw: rate, value), R per axis.
    ParamDef { name: "MPC_QX_W", kind: Real, default: 1.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "x subsystem weight on body rate" },
    ParamDef { name: "MPC_QX_ANG", kind: Real, default: 1.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "x subsystem weight on pitch angle" },
    ParamDef { name: "MPC_QX_VEL", kind: Real, default: 500.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "x subsystem weight on velocity" },
    ParamDef { name: "MPC_QX_POS", kind: Real, default: 1000.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "x subsystem weight on position; must be > 0 (PARAM_SET 0 is refused: unweighted, the terminal LQR would not stabilise it)" },
    ParamDef { name: "MPC_QY_W", kind: Real, default: 1.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "y subsystem weight on body rate" },
    ParamDef { name: "MPC_QY_ANG", kind: Real, default: 1.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "y subsystem weight on roll angle" },
    ParamDef { name: "MPC_QY_VEL", kind: Real, default: 500.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "y subsystem weight on velocity" },
    ParamDef { name: "MPC_QY_POS", kind: Real, default: 1000.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "y subsystem weight on position; must be > 0 (PARAM_SET 0 is refused: unweighted, the terminal LQR would not stabilise it)" },
    ParamDef { name: "MPC_QZ_VEL", kind: Real, default: 30.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "z subsystem weight on vertical velocity" },
    ParamDef { name: "MPC_QZ_POS", kind: Real, default: 1000.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "z subsystem weight on altitude; must be > 0 (PARAM_SET 0 is refused: unweighted, the terminal LQR would not stabilise it)" },
    ParamDef { name: "MPC_QYAW_RATE", kind: Real, default: 200.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "yaw subsystem weight on yaw rate" },
    ParamDef { name: "MPC_QYAW_ANG", kind: Real, default: 1000.0, min: 0.0, max: 1e6, unit: "", mutability: Runtime, doc: "yaw subsystem weight on yaw; must be > 0 (PARAM_SET 0 is refused: unweighted, the terminal LQR would not stabilise it)" },
    ParamDef { name: "MPC_RX", kind: Real, default: 1.0, min: 1e-6, max: 1e6, unit: "", mutability: Runtime, doc: "x subsystem input weight R" },
    ParamDef { name: "MPC_RY", kind: Real, default: 1.0, min: 1e-6, max: 1e6, unit: "", mutability: Runtime, doc: "y subsystem input weight R" },
    ParamDef { name: "MPC_RZ", kind: Real, default: 0.3, min: 1e-6, max: 1e6, unit: "", mutability: Runtime, doc: "z subsystem input weight R" },
    ParamDef { name: "MPC_RYAW", kind: Real, default: 1.0, min: 1e-6, max: 1e6, unit: "", mutability: Runtime, doc: "yaw subsystem input weight R" },
    ParamDef { name: "MPC_OBS_P1", kind: Real, default: 0.5, min: 0.0, max: 0.99, unit: "", mutability: SetupOnly, doc: "z disturbance observer pole 1 (discrete)" },
    ParamDef { name: "MPC_OBS_P2", kind: Real, default: 0.6, min: 0.0, max: 0.99, unit: "", mutability: SetupOnly, doc: "z disturbance observer pole 2 (discrete)" },
    ParamDef { name: "MPC_OBS_P3", kind: Real, default: 0.7, min: 0.0, max: 0.99, unit: "", mutability: SetupOnly, doc: "z disturbance observer pole 3 (discrete)" },
    // Reference path limits.
    ParamDef { name: "MPC_XY_CRUISE", kind: Real, default: 2.0, min: 0.1, max: 10.0, unit: "m/s", mutability: Runtime, doc: "Horizontal cruise speed in missions" },
    ParamDef { name: "MPC_Z_VEL_UP", kind: Real, default: 1.0, min: 0.1, max: 5.0, unit: "m/s", mutability: Runtime, doc: "Maximum climb speed of the reference" },
    ParamDef { name: "MPC_Z_VEL_DN", kind: Real, default: 0.7, min: 0.1, max: 5.0, unit: "m/s", mutability: Runtime, doc: "Maximum descent speed of the reference" },
    ParamDef { name: "MPC_LAND_SPEED", kind: Real, default: 0.5, min: 0.1, max: 2.0, unit: "m/s", mutability: Runtime, doc: "Descent speed in the last metres of a landing" },
    ParamDef { name: "MPC_ACC_MAX", kind: Real, default: 0.3, min: 0.05, max: 2.0, unit: "m/s^2", mutability: Runtime,
        doc: "Reference acceleration limit (the 2 degree tilt limit caps the vehicle near 0.34 m/s^2)" },
    ParamDef { name: "MPC_YAW_RATE", kind: Real, default: 20.0, min: 1.0, max: 180.0, unit: "deg/s", mutability: Runtime, doc: "Yaw rate of the reference" },
    // Mission and return.
    ParamDef { name: "MIS_TAKEOFF_ALT", kind: Real, default: 2.5, min: 0.5, max: 100.0, unit: "m", mutability: Runtime, doc: "Takeoff altitude above home when the command gives none" },
    ParamDef { name: "MIS_DIST_MAX", kind: Real, default: 2000.0, min: 10.0, max: 100000.0, unit: "m", mutability: Runtime, doc: "Mission items farther than this from home are refused" },
    ParamDef { name: "MIS_ALT_MAX", kind: Real, default: 120.0, min: 1.0, max: 1000.0, unit: "m", mutability: Runtime, doc: "Mission altitudes above home higher than this are refused" },
    ParamDef { name: "NAV_ACC_RAD", kind: Real, default: 1.0, min: 0.05, max: 50.0, unit: "m", mutability: Runtime, doc: "Default acceptance radius when an item gives none" },
    ParamDef { name: "RTL_RETURN_ALT", kind: Real, default: 5.0, min: 0.5, max: 200.0, unit: "m", mutability: Runtime, doc: "Minimum altitude above home flown back at in RTL" },
    // Commander and failsafes.
    ParamDef { name: "COM_DISARM_LAND", kind: Real, default: 2.0, min: 0.1, max: 60.0, unit: "s", mutability: Runtime, doc: "Auto-disarm delay after landing is detected" },
    ParamDef { name: "COM_DL_LOSS_T", kind: Real, default: 10.0, min: 1.0, max: 300.0, unit: "s", mutability: Runtime, doc: "Ground-station link loss timeout (wall clock)" },
    ParamDef { name: "NAV_DLL_ACT", kind: Int, default: 1.0, min: 0.0, max: 2.0, unit: "", mutability: Runtime,
        doc: "Action on ground-station link loss during a mission: 0 continue, 1 return to launch, 2 land" },
    ParamDef { name: "COM_OF_LOSS_T", kind: Real, default: 1.0, min: 0.05, max: 60.0, unit: "s", mutability: Runtime,
        doc: "Offboard setpoint loss timeout (PX4): OFFBOARD needs a valid setpoint younger than this (vehicle time; see docs/mavlink.md)" },
    ParamDef { name: "COM_OBL_RC_ACT", kind: Int, default: 0.0, min: 0.0, max: 5.0, unit: "", mutability: Runtime,
        doc: "Action on offboard loss (PX4 values): 0 position, 1 altitude, 2 manual (without sticks all hold position), 3 return, 4 land, 5 hold" },
    ParamDef { name: "COM_PLANT_LOSS_T", kind: Real, default: 1.0, min: 0.1, max: 60.0, unit: "s", mutability: Runtime, doc: "Plant link loss timeout (wall clock)" },
    // Geofence (PX4's names, values and defaults).
    ParamDef { name: "GF_ACTION", kind: Int, default: 2.0, min: 0.0, max: 5.0, unit: "", mutability: Runtime,
        doc: "Geofence breach action (PX4 values): 0 none, 1 warning, 2 hold, 3 return, 4 terminate (motors off), 5 land; also refuses arming outside the fence unless 0" },
    ParamDef { name: "GF_MAX_HOR_DIST", kind: Real, default: 0.0, min: 0.0, max: 10000.0, unit: "m", mutability: Runtime,
        doc: "Largest horizontal distance from home before a geofence breach; 0 = off" },
    ParamDef { name: "GF_MAX_VER_DIST", kind: Real, default: 0.0, min: 0.0, max: 10000.0, unit: "m", mutability: Runtime,
        doc: "Largest height above home before a geofence breach; 0 = off" },
    ParamDef { name: "BAT_CAPACITY", kind: Real, default: 10000.0, min: 100.0, max: 100000.0, unit: "mAh", mutability: Runtime, doc: "Simulated battery capacity" },
    // Flight logs (issue 13, logs helper): PX4's logger parameter, PX4's values and default.
    ParamDef { name: "SDLOG_MODE", kind: Int, default: 0.0, min: -1.0, max: 2.0, unit: "", mutability: Runtime,
        doc: "When the ULog flight log is written (PX4 values): -1 never, 0 from arming to disarming, 1 from boot until the first disarm, 2 from boot until shutdown" },
    // Failure injection and the low-battery failsafe (helper px4misc, issue 13; PX4's names,
    // values and defaults: mavlink_receiver.cpp, lib/battery, commander/failsafe).
    ParamDef { name: "SYS_FAILURE_EN", kind: Int, default: 0.0, min: 0.0, max: 1.0, unit: "", mutability: Runtime,
        doc: "Failure injection (MAV_CMD_INJECT_FAILURE): 0 refused (DENIED), 1 enabled" },
    ParamDef { name: "COM_LOW_BAT_ACT", kind: Int, default: 0.0, min: 0.0, max: 3.0, unit: "", mutability: Runtime,
        doc: "Low-battery failsafe (PX4 values): 0 warning only, 1 return (land at emergency), 2 land at critical, 3 return at critical, land at emergency" },
    ParamDef { name: "BAT_LOW_THR", kind: Real, default: 0.15, min: 0.12, max: 0.5, unit: "", mutability: Runtime,
        doc: "Low battery level (remaining fraction): a warning" },
    ParamDef { name: "BAT_CRIT_THR", kind: Real, default: 0.07, min: 0.05, max: 0.25, unit: "", mutability: Runtime,
        doc: "Critical battery level (remaining fraction): COM_LOW_BAT_ACT" },
    ParamDef { name: "BAT_EMERGEN_THR", kind: Real, default: 0.05, min: 0.03, max: 0.1, unit: "", mutability: Runtime,
        doc: "Emergency battery level (remaining fraction): land unless COM_LOW_BAT_ACT is 0" },
];
