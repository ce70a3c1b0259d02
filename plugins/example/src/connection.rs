//! A simulated connection several devices share (a robot controller's socket carrying its
//! arm and its tool-port gripper; see [`tendon_plugin_api::shared`]). Every read and write
//! of a device on it is one transfer; `lost_after_transfers` makes the connection drop after
//! that many, as an unplugged cable does, and every device on it faults.

use std::sync::{
    Arc,
    atomic::{AtomicU64, Ordering},
};

use serde::Deserialize;
use tendon_plugin_api::{DriverError, SharedConnections};

/// A device's `connection: (...)` in its config: the same on every device that names it.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConnectionConfig {
    pub name: String,
    #[serde(default)]
    pub lost_after_transfers: Option<u64>,
}

/// One simulated connection.
#[derive(Debug)]
pub struct SimConnection {
    config: ConnectionConfig,
    transfers: AtomicU64,
}

static CONNECTIONS: SharedConnections<SimConnection> = SharedConnections::new();

impl SimConnection {
    /// The connection `config` names, shared with the devices already on it; refused if
    /// they opened it with other settings.
    pub fn open(config: &ConnectionConfig) -> Result<Arc<SimConnection>, DriverError> {
        let connection = CONNECTIONS.get_or_open(&config.name, || {
            Ok(SimConnection {
                config: config.clone(),
                transfers: AtomicU64::new(0),
            })
        })?;
        if connection.config != *config {
            return Err(DriverError::new(format!(
                "connection `{}` is open with {:?}; this device asks for {config:?}: every \
                 device on one connection must describe it alike",
                config.name, connection.config
            )));
        }
        Ok(connection)
    }

    /// One exchange over the connection, or the error of a connection that is gone.
    pub fn transfer(&self) -> Result<(), DriverError> {
        let n = self.transfers.fetch_add(1, Ordering::SeqCst) + 1;
        match self.config.lost_after_transfers {
            Some(limit) if n > limit => Err(DriverError::new(format!(
                "connection `{}` lost (after {limit} transfers)",
                self.config.name
            ))),
            _ => Ok(()),
        }
    }
}
