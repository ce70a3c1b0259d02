//! A rig's devices as the tree validator sees them.

use super::compile::DeviceCatalog;
use crate::host::rig::Rig;

impl DeviceCatalog for Rig {
    fn device_kind(&self, name: &str) -> Option<String> {
        self.device(name).map(|d| d.kind.as_str().to_string())
    }
    fn device_names(&self) -> Vec<String> {
        self.devices().iter().map(|d| d.name.clone()).collect()
    }
    fn describe(&self) -> String {
        format!("rig `{}` ({})", self.name, self.path.display())
    }
}
