//! The `gemfire` command line: parses flags, runs one subcommand, maps errors to exit codes.
//!
//! Exit codes: 0 success, 1 a render or I/O failure, 2 bad usage or input.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use gemfire::materials_cmd::{materials_table, Format};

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
    /// Print every material preset with n at the Fraunhofer lines, V_D and DISP.
    Materials {
        /// Output format.
        #[arg(long, value_enum, default_value = "table")]
        format: Format,
    },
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
    }
}
