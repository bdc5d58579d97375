//! The `gemfire` command line: parses flags, runs one subcommand, maps errors to exit codes.
//!
//! Exit codes: 0 success, 1 a render or I/O failure, 2 bad usage or input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use gemfire::materials_cmd::{materials_table, Format};
use gemfire::render::{run, RunOptions};
use gemfire::resolve::resolve;
use gemfire::sequence::{self, SequenceError, WavelengthMode, DEFAULT_SEQUENCE};

#[derive(Parser)]
#[command(
    name = "gemfire",
    version,
    about = "Renders light dispersion in crystals and gems"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a sequence to one OpenEXR file per frame.
    Render(RenderArgs),
    /// Print every material preset with n at the Fraunhofer lines, V_D and DISP.
    Materials {
        /// Output format.
        #[arg(long, value_enum, default_value = "table")]
        format: Format,
    },
    /// Write a tone-mapped sRGB PNG of an EXR frame.
    Preview {
        /// The EXR frame.
        frame: PathBuf,
        /// Output PNG (default: beside the frame).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Exposure in stops.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        exposure: f32,
    },
    /// Check a sequence file and print it back with every default filled in.
    Check {
        /// The sequence file (default: the built-in turntable).
        sequence: Option<PathBuf>,
    },
}

#[derive(clap::Args)]
struct RenderArgs {
    /// The sequence file (default: the built-in turntable).
    sequence: Option<PathBuf>,
    /// Samples per pixel.
    #[arg(long)]
    spp: Option<u32>,
    /// Monochromatic rays per split.
    #[arg(long)]
    wavelengths: Option<u32>,
    /// How the wavelengths of a split are placed.
    #[arg(long, value_enum)]
    wavelength_mode: Option<WavelengthMode>,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_resolution)]
    resolution: Option<(u32, u32)>,
    /// Render threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Output directory.
    #[arg(long)]
    out: Option<String>,
    /// Render only the first N frames of the sequence.
    #[arg(long)]
    max_frames: Option<u32>,
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?} is not WIDTHxHEIGHT"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("{s:?} is not WIDTHxHEIGHT"))
    };
    Ok((p(w)?, p(h)?))
}

fn load(path: Option<&Path>) -> Result<(sequence::SequenceSpec, String, PathBuf), SequenceError> {
    match path {
        Some(p) => Ok((
            sequence::load(p)?,
            p.display().to_string(),
            p.parent().map(Path::to_path_buf).unwrap_or_default(),
        )),
        None => Ok((
            sequence::parse(DEFAULT_SEQUENCE, "<built-in turntable.ron>")?,
            "<built-in turntable.ron>".into(),
            PathBuf::from("."),
        )),
    }
}

fn render(args: RenderArgs) -> Result<(), ExitCode> {
    let fail = |code: u8| {
        move |e: &dyn std::fmt::Display| {
            eprintln!("gemfire: {e}");
            ExitCode::from(code)
        }
    };
    let (mut spec, file, base) = load(args.sequence.as_deref()).map_err(|e| fail(2)(&e))?;
    if let Some(v) = args.spp {
        spec.tracer.spp = v;
    }
    if let Some(v) = args.wavelengths {
        spec.tracer.wavelengths = v;
    }
    if let Some(v) = args.wavelength_mode {
        spec.tracer.wavelength_mode = v;
    }
    if let Some(v) = args.resolution {
        spec.output.resolution = v;
    }
    if let Some(v) = args.out {
        spec.output.dir = v;
    }
    if args.threads == Some(0) {
        return Err(fail(2)(&"--threads must be at least 1"));
    }
    let count = args.max_frames.map_or(spec.frames, |m| m.min(spec.frames));
    let mut scene = resolve(spec, &file, &base).map_err(|e| fail(2)(&e))?;
    let frames: Vec<u32> = (0..count).collect();
    run(
        &mut scene,
        &frames,
        &RunOptions {
            threads: args.threads,
        },
    )
    .map_err(|e| fail(1)(&e))?;
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match cli.command {
        Command::Materials { format } => {
            print!("{}", materials_table(format));
            ExitCode::SUCCESS
        }
        Command::Check { sequence } => {
            match load(sequence.as_deref()).and_then(|(spec, file, base)| {
                let text = sequence::to_ron(&spec);
                resolve(spec, &file, &base).map(|_| text)
            }) {
                Ok(text) => {
                    println!("{text}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("gemfire: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Preview {
            frame,
            output,
            exposure,
        } => {
            let out = output.unwrap_or_else(|| frame.with_extension("png"));
            let film = match gemfire::film::Film::read_exr(&frame) {
                Ok(f) => f,
                Err(e) => {
                    eprintln!("gemfire: {}: {e}", frame.display());
                    return ExitCode::from(1);
                }
            };
            match gemfire::preview::write_preview(&film, exposure, &out) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("gemfire: {}: {e}", out.display());
                    ExitCode::from(1)
                }
            }
        }
        Command::Render(args) => match render(args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(code) => code,
        },
    }
}
