//! Python bindings of rdv (placeholder until the Python issue lands).

pub use rdv_core;
