//! The random generator the C API owns: the core's xoshiro256++ with a state the checkpoint
//! can store (32 bytes), the generator the harness uses.

pub use causal_probe_core::rng::Xoshiro as HostRng;
