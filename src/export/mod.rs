//! The occupant for other engines: `mjcf` writes it as a MuJoCo model.

pub mod mjcf;
