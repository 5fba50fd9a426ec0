//! Integration tests: whole workflows and bad input, one binary with a module per area.
mod cli;
