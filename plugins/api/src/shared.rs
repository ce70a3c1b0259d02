//! One connection, several devices: a UR controller's RTDE stream carries the arm's state and
//! its wrist F/T; its tool port carries the gripper. Each device is its own [`Driver`]
//! (its own thread, limits, watchdog and faults in the host), and the drivers of one plugin
//! that name the same connection share it through a [`SharedConnections`] registry: the first
//! to open it opens it, the others get the same one, and it closes when the last device
//! holding it is dropped. A connection lost faults every device on it, each through its own
//! `read` or `write`.
//!
//! [`Driver`]: crate::Driver

use std::sync::{Arc, Mutex, Weak};

use crate::DriverError;

/// The open connections of one kind in a plugin, by key (an address, a port): a `static` in
/// the plugin, shared by its drivers.
pub struct SharedConnections<C> {
    open: Mutex<Vec<(String, Weak<C>)>>,
}

impl<C> Default for SharedConnections<C> {
    fn default() -> Self {
        Self::new()
    }
}

impl<C> SharedConnections<C> {
    pub const fn new() -> Self {
        SharedConnections {
            open: Mutex::new(Vec::new()),
        }
    }

    /// The connection `key`: the one a device still holds, or a new one from `open`. Opening
    /// holds the registry, so two devices opening the same connection at once open it once
    /// (and other keys wait for it). An `open` that fails leaves nothing behind.
    pub fn get_or_open(
        &self,
        key: &str,
        open: impl FnOnce() -> Result<C, DriverError>,
    ) -> Result<Arc<C>, DriverError> {
        let mut connections = self.open.lock().unwrap_or_else(|p| p.into_inner());
        connections.retain(|(_, weak)| weak.strong_count() > 0);
        if let Some(live) = connections
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, weak)| weak.upgrade())
        {
            return Ok(live);
        }
        let connection = Arc::new(open()?);
        connections.push((key.to_string(), Arc::downgrade(&connection)));
        Ok(connection)
    }

    /// How many connections are open.
    pub fn open_count(&self) -> usize {
        let connections = self.open.lock().unwrap_or_else(|p| p.into_inner());
        connections
            .iter()
            .filter(|(_, weak)| weak.strong_count() > 0)
            .count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_naming_one_connection_share_it_until_the_last_lets_go() {
        static CONNECTIONS: SharedConnections<String> = SharedConnections::new();
        let mut opened = 0;
        let mut open = |key: &str| {
            CONNECTIONS.get_or_open(key, || {
                opened += 1;
                Ok(format!("socket to {key}"))
            })
        };
        let arm = open("ur-1").unwrap();
        let gripper = open("ur-1").unwrap();
        let other = open("ur-2").unwrap();
        assert!(Arc::ptr_eq(&arm, &gripper));
        assert!(!Arc::ptr_eq(&arm, &other));
        drop(arm);
        // The gripper still holds it: the same connection.
        let again = open("ur-1").unwrap();
        assert!(Arc::ptr_eq(&again, &gripper));
        drop((again, gripper, other));
        assert_eq!(CONNECTIONS.open_count(), 0);
        // Everyone let go: the next device opens it afresh.
        let _fresh = open("ur-1").unwrap();
        assert_eq!(opened, 3);
    }

    #[test]
    fn a_failed_open_leaves_nothing_behind() {
        static CONNECTIONS: SharedConnections<u32> = SharedConnections::new();
        let err = CONNECTIONS
            .get_or_open("x", || Err(DriverError::new("no route to host")))
            .err()
            .unwrap();
        assert_eq!(err.message, "no route to host");
        assert_eq!(*CONNECTIONS.get_or_open("x", || Ok(7)).unwrap(), 7);
    }
}
