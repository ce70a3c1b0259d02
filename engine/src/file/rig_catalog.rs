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
    fn joints(&self, name: &str) -> Option<Vec<(String, f64, f64)>> {
        let d = self.device(name)?;
        let j = &d.limits.joints;
        (!j.is_empty()).then(|| j.iter().map(|j| (j.name.clone(), j.min, j.max)).collect())
    }
    fn describe(&self) -> String {
        format!("rig `{}` ({})", self.name, self.path.display())
    }
}
