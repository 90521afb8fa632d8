//! The simulation-control parameter service: PARAM_* on a socket of its own, so a user's script can
//! add payload, rotor bias or wind mid-flight (scenario S4) without touching the autopilot link.

use crate::disturbance::Disturbances;
use mavlink::dialects::common::{MavMessage, MavParamType, PARAM_VALUE_DATA};

/// One simulation parameter.
#[derive(Clone, Copy, Debug)]
pub struct SimParam {
    /// MAVLink param_id.
    pub name: &'static str,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// What it does.
    pub doc: &'static str,
}

/// Every parameter, in index order.
pub const SIM_PARAMS: [SimParam; 5] = [
    SimParam {
        name: "SIM_PAYLOAD_KG",
        min: 0.0,
        max: 50.0,
        doc: "payload added to the 8 kg vehicle, kg",
    },
    SimParam {
        name: "SIM_ROTOR_BIAS",
        min: -1.5,
        max: 1.5,
        doc: "added to every rotor input before the clip to [0, 1.5]",
    },
    SimParam {
        name: "SIM_WIND_E_N",
        min: -500.0,
        max: 500.0,
        doc: "constant external force east, N",
    },
    SimParam {
        name: "SIM_WIND_N_N",
        min: -500.0,
        max: 500.0,
        doc: "constant external force north, N",
    },
    SimParam {
        name: "SIM_WIND_U_N",
        min: -500.0,
        max: 500.0,
        doc: "constant external force up, N",
    },
];

fn get(d: &Disturbances, index: usize) -> f64 {
    match index {
        0 => d.extra_mass_kg,
        1 => d.rotor_bias,
        2 => d.wind_enu_n[0],
        3 => d.wind_enu_n[1],
        _ => d.wind_enu_n[2],
    }
}

fn set(d: &mut Disturbances, index: usize, v: f64) {
    match index {
        0 => d.extra_mass_kg = v,
        1 => d.rotor_bias = v,
        2 => d.wind_enu_n[0] = v,
        3 => d.wind_enu_n[1] = v,
        _ => d.wind_enu_n[2] = v,
    }
}

fn index_of(param_id: &[u8]) -> Option<usize> {
    let end = param_id
        .iter()
        .position(|&b| b == 0)
        .unwrap_or(param_id.len());
    let name = std::str::from_utf8(&param_id[..end]).ok()?;
    SIM_PARAMS.iter().position(|p| p.name == name)
}

fn value_msg(d: &Disturbances, index: usize) -> MavMessage {
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: get(d, index) as f32,
        param_count: SIM_PARAMS.len() as u16,
        param_index: index as u16,
        param_id: SIM_PARAMS[index].name.into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}

/// The answer to one inbound message.
#[derive(Clone, Debug, Default)]
pub struct Reply {
    /// Messages to send back to the requester.
    pub messages: Vec<MavMessage>,
    /// A refusal or a change, for the log.
    pub note: Option<String>,
    /// Whether the disturbances changed.
    pub changed: bool,
}

/// Handle one message against the disturbances; non-PARAM messages get an empty reply.
pub fn handle(msg: &MavMessage, d: &mut Disturbances) -> Reply {
    let mut reply = Reply::default();
    match msg {
        MavMessage::PARAM_REQUEST_LIST(_) => {
            reply.messages = (0..SIM_PARAMS.len()).map(|i| value_msg(d, i)).collect();
        }
        MavMessage::PARAM_REQUEST_READ(r) => {
            let index = if r.param_index >= 0 {
                Some(r.param_index as usize).filter(|&i| i < SIM_PARAMS.len())
            } else {
                index_of(&r.param_id[..])
            };
            match index {
                Some(i) => reply.messages.push(value_msg(d, i)),
                None => reply.note = Some("PARAM_REQUEST_READ for an unknown parameter".into()),
            }
        }
        MavMessage::PARAM_SET(s) => match index_of(&s.param_id[..]) {
            None => reply.note = Some("PARAM_SET for an unknown parameter".into()),
            Some(i) => {
                let p = &SIM_PARAMS[i];
                let v = f64::from(s.param_value);
                if v.is_finite() && (p.min..=p.max).contains(&v) {
                    set(d, i, v);
                    reply.changed = true;
                    reply.note = Some(format!("{} set to {v}", p.name));
                } else {
                    reply.note = Some(format!(
                        "{} = {v} refused (range [{}, {}]); keeping {}",
                        p.name,
                        p.min,
                        p.max,
                        get(d, i)
                    ));
                }
                // The echo carries the value in effect, so a refused set shows the old one.
                reply.messages.push(value_msg(d, i));
            }
        },
        _ => {}
    }
    reply
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{
        PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA,
    };

    fn set_msg(name: &str, v: f32) -> MavMessage {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: v,
            target_system: 0,
            target_component: 0,
            param_id: name.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })
    }

    fn echoed(r: &Reply) -> (String, f32) {
        let MavMessage::PARAM_VALUE(v) = &r.messages[0] else {
            panic!("no PARAM_VALUE")
        };
        (v.param_id.to_str().unwrap().to_string(), v.param_value)
    }

    #[test]
    fn set_applies_and_echoes_the_new_value() {
        let mut d = Disturbances::default();
        let r = handle(&set_msg("SIM_PAYLOAD_KG", 2.0), &mut d);
        assert!(r.changed);
        assert_eq!(d.extra_mass_kg, 2.0);
        assert_eq!(echoed(&r), ("SIM_PAYLOAD_KG".into(), 2.0));
        handle(&set_msg("SIM_WIND_U_N", -3.0), &mut d);
        assert_eq!(d.wind_enu_n[2], -3.0);
    }

    #[test]
    fn nan_and_out_of_range_are_refused_with_the_old_value() {
        let mut d = Disturbances::default();
        handle(&set_msg("SIM_ROTOR_BIAS", -0.1), &mut d);
        for bad in [f32::NAN, 2.0, f32::INFINITY] {
            let r = handle(&set_msg("SIM_ROTOR_BIAS", bad), &mut d);
            assert!(!r.changed);
            assert_eq!(echoed(&r), ("SIM_ROTOR_BIAS".into(), -0.1));
        }
        assert_eq!(d.rotor_bias, f64::from(-0.1f32));
        let r = handle(&set_msg("SIM_PAYLOAD_KG", -1.0), &mut d);
        assert_eq!(echoed(&r).1, 0.0);
        let r = handle(&set_msg("NOPE", 1.0), &mut d);
        assert!(r.messages.is_empty() && r.note.is_some());
    }

    #[test]
    fn list_and_read_answer_every_parameter() {
        let mut d = Disturbances::default();
        let list = handle(
            &MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA::default()),
            &mut d,
        );
        assert_eq!(list.messages.len(), 5);
        let read = |index: i16, name: &str, d: &mut Disturbances| {
            handle(
                &MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                    param_index: index,
                    target_system: 0,
                    target_component: 0,
                    param_id: name.into(),
                }),
                d,
            )
        };
        assert_eq!(echoed(&read(-1, "SIM_WIND_N_N", &mut d)).0, "SIM_WIND_N_N");
        assert_eq!(echoed(&read(1, "", &mut d)).0, "SIM_ROTOR_BIAS");
        assert!(read(9, "", &mut d).messages.is_empty());
    }
}
