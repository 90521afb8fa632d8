//! Parameters persist across an autopilot restart (atomic file), and `--instance K` runs several
//! vehicles side by side with system ids 1 + K.

use mavlink::dialects::common::*;
use sitl_harness::{Program, Sitl, SitlOptions};
use std::time::Duration;

fn options() -> SitlOptions {
    let exe = env!("CARGO_BIN_EXE_sitl-proc");
    SitlOptions::new(
        Program::new(exe, &["plant"]),
        Program::new(exe, &["autopilot"]),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn parameters_survive_a_restart() {
    let file =
        std::env::temp_dir().join(format!("sitl-persist-{}/params.toml", std::process::id()));
    let _ = std::fs::remove_file(&file);
    let mut o = options();
    o.params_file = Some(file.clone());
    {
        let mut s = Sitl::start(o.clone()).await.unwrap();
        let c = s.mavsdk_client().unwrap();
        c.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
        assert_eq!(
            c.param_set("MIS_TAKEOFF_ALT", 6.5, MavParamType::MAV_PARAM_TYPE_REAL32)
                .await
                .unwrap(),
            (6.5, MavParamType::MAV_PARAM_TYPE_REAL32)
        );
        // INT32, bytewise as MAVSDK sends it.
        let (v, t) = c
            .param_set(
                "MPC_CONTROLLER",
                f32::from_bits(1),
                MavParamType::MAV_PARAM_TYPE_INT32,
            )
            .await
            .unwrap();
        assert_eq!((v.to_bits(), t), (1, MavParamType::MAV_PARAM_TYPE_INT32));
        // A refused value is not persisted.
        assert_eq!(
            c.param_set("RTL_RETURN_ALT", -3.0, MavParamType::MAV_PARAM_TYPE_REAL32)
                .await
                .unwrap()
                .0,
            5.0
        );
        let all = c.param_list().await.unwrap();
        assert!(
            all.len() > 30 && all.contains_key("MPC_N"),
            "{} params",
            all.len()
        );
        s.stop().await;
    }
    assert!(file.exists());
    let mut s = Sitl::start(o).await.unwrap();
    let c = s.gcs_client().unwrap();
    c.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
    assert_eq!(c.param_get("MIS_TAKEOFF_ALT").await.unwrap().0, 6.5);
    assert_eq!(c.param_get("MPC_CONTROLLER").await.unwrap().0.to_bits(), 1);
    assert_eq!(c.param_get("RTL_RETURN_ALT").await.unwrap().0, 5.0);
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_instances_side_by_side() {
    let mut o1 = options();
    o1.instance = 1;
    let mut o2 = options();
    o2.instance = 2;
    let mut a = Sitl::start(o1).await.unwrap();
    let mut b = Sitl::start(o2).await.unwrap();
    let (ca, cb) = (a.mavsdk_client().unwrap(), b.mavsdk_client().unwrap());
    ca.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
    cb.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
    let sys_a = ca
        .wait_for(Duration::from_secs(3), "hb", |r| {
            matches!(r.msg, MavMessage::HEARTBEAT(_)).then_some(r.sysid)
        })
        .await
        .unwrap();
    let sys_b = cb
        .wait_for(Duration::from_secs(3), "hb", |r| {
            matches!(r.msg, MavMessage::HEARTBEAT(_)).then_some(r.sysid)
        })
        .await
        .unwrap();
    assert_eq!((sys_a, sys_b), (2, 3));
    // Both fly independently.
    for c in [&ca, &cb] {
        c.wait_armable(60.0, Duration::from_secs(20)).await.unwrap();
        c.arm().await.unwrap();
        c.takeoff().await.unwrap();
    }
    for c in [&ca, &cb] {
        c.wait_until(60.0, Duration::from_secs(30), "airborne", |c| {
            c.relative_alt_m().map(|z| z > 2.0).unwrap_or(false)
        })
        .await
        .unwrap();
    }
    a.stop().await;
    b.stop().await;
}
