//! gemfire's integration tests, one module per topic (ripgrep's layout).

mod util;

mod colour;
mod dispersion;
mod optics;
mod spectrum;
