//! `tendon devices`: the live devices and their info.

use crate::DevicesArgs;
use serde_json::json;
use std::process::ExitCode;
use std::time::Duration;
use tendon::transport::{self};

/// Every live device token on the session: (rig, device).
pub(crate) fn live_devices(
    session: &zenoh::Session,
    rig: Option<&str>,
    timeout: Duration,
) -> Result<Vec<(String, String)>, String> {
    use zenoh::Wait;
    let pattern = match rig {
        Some(r) => transport::RigKeys::new(r)
            .map_err(|e| e.to_string())?
            .all_devices(),
        None => "tendon/*/dev/*".to_string(),
    };
    let replies = session
        .liveliness()
        .get(pattern)
        .timeout(timeout)
        .wait()
        .map_err(|e| e.to_string())?;
    let mut found = Vec::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Some(transport::Topic::DeviceToken { rig, device }) =
                transport::Topic::parse(sample.key_expr().as_str())
        {
            found.push((rig, device));
        }
    }
    found.sort();
    found.dedup();
    Ok(found)
}

/// `tendon devices`: the live devices and their info.
pub(crate) fn devices(args: DevicesArgs) -> ExitCode {
    let session = match transport::session::open(&args.net.or_default_connect()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let code = devices_on(&session, &args);
    transport::session::close(&session);
    code
}

pub(crate) fn devices_on(session: &zenoh::Session, args: &DevicesArgs) -> ExitCode {
    use zenoh::Wait;
    let timeout = Duration::from_secs_f64(args.timeout.clamp(0.01, 60.0));
    let found = match live_devices(session, args.rig.as_deref(), timeout) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    if found.is_empty() {
        eprintln!("no live devices found");
        return ExitCode::FAILURE;
    }
    let mut list = Vec::new();
    for (rig, device) in found {
        let keys = match transport::RigKeys::new(&rig) {
            Ok(k) => k,
            Err(_) => continue,
        };
        let info = session
            .get(keys.info(&device))
            .timeout(timeout)
            .wait()
            .ok()
            .and_then(|replies| replies.recv().ok())
            .and_then(|reply| {
                reply
                    .result()
                    .ok()
                    .map(|s| s.payload().to_bytes().into_owned())
            })
            .and_then(|bytes| {
                transport::messages::decode::<transport::messages::InfoMsg>(&bytes).ok()
            });
        list.push((rig, device, info));
    }
    if args.json {
        let v: Vec<_> = list
            .iter()
            .map(|(rig, device, info)| json!({"rig": rig, "device": device, "info": info}))
            .collect();
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return ExitCode::SUCCESS;
    }
    for (rig, device, info) in &list {
        let mount = |i: &transport::messages::InfoMsg| match &i.mounted_on {
            Some(m) => format!(
                ", mounted on `{}` at {:?} {:?}",
                m.device, m.transform.position, m.transform.orientation
            ),
            None => String::new(),
        };
        match info {
            Some(i) => println!(
                "{rig}/{device}: {} {} (plugin {}, driver {}), {} Hz, max age {:.0} ms, queue {} \
                 samples, {} lost before the host, {}{}",
                i.kind,
                i.description
                    .as_ref()
                    .map(|d| d.model.as_str())
                    .unwrap_or("?"),
                i.plugin,
                i.driver,
                i.rate_hz,
                i.max_age_ns as f64 / 1e6,
                i.queue_depth,
                i.device_lost,
                i.health,
                mount(i)
            ),
            None => println!("{rig}/{device}: live, but its info did not answer"),
        }
    }
    ExitCode::SUCCESS
}
