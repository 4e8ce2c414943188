//! Studies over sweeps: so far the sensitivity analyses (Morris screening, Sobol indices from Saltelli
//! samples). The population comfort statistics and the seat design-space exploration follow.

pub mod sensitivity;
