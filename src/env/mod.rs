//! The stacking environment: maps of the scene and where a rock goes.

pub mod observe;
