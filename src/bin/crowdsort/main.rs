//! The `crowdsort` command line: argument parsing, progress bars and printing. All the work is
//! done by the library; see `crowdsort --help`.

mod detect;
mod eval;
mod table;

use clap::{Parser, Subcommand};

/// Multi-object tracking for crowded scenes, with TrackEval-exact evaluation.
#[derive(Parser)]
#[command(name = "crowdsort", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Score tracker results against MOTChallenge ground truth (HOTA, CLEAR, Identity), exactly
    /// as TrackEval does.
    Eval(eval::EvalArgs),
    /// Detect objects in an image or a folder of images with a YOLO ONNX model.
    Detect(detect::DetectArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Eval(args) => eval::run(&args),
        Command::Detect(args) => detect::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
