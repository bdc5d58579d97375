//! gemfire's integration tests, one module per topic (ripgrep's layout).

mod util;

mod animation;
mod colour;
mod dispersion;
mod environment;
mod farm;
mod hostile;
mod optics;
mod output;
mod render;
mod sequences;
mod shapes;
mod spectrum;
