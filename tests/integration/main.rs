//! Integration tests: whole workflows and bad input, one binary with a module per area.

mod damaged;
mod faults;
mod fuzz_replay;
mod mapping_stress;
mod relight_stress;
