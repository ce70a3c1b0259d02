//! Sensor models: optical proximity (000), tactile cells (002, 004), wrist F/T (003) and the
//! palm mouse sensor (003), each with configurable, seeded noise.

pub mod ft;
pub mod mouse;
pub mod noise;
pub mod proximity;
pub mod tactile;
