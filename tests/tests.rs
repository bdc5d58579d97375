//! gemfire's integration tests, one module per topic (ripgrep's layout).

mod util;

mod animation;
mod colour;
mod compositing;
mod dispersion;
mod farm;
mod optics;
mod output;
mod render;
mod reports;
mod resume;
mod sequences;
mod shapes;
mod spectrum;
