//! The `crowdsort` command line: argument parsing, progress bars and printing. All the work is
//! done by the library; see `crowdsort --help`.

mod backend;
mod bench;
mod bench_density;
mod bench_kernels;
mod bench_scale;
mod bench_scale_plot;
mod bench_scale_report;
mod bench_soak;
mod checks;
mod cmc;
mod demo;
mod demo_sheet;
mod detect;
mod dets;
mod eval;
mod fit;
mod frames;
mod interrupt;
mod kernels;
mod outputs;
mod plot;
mod presets;
mod resume;
mod runtime_dir;
mod source;
mod synth;
mod table;
mod track;
mod video_in;
mod video_out;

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
    /// The built-in showcase: a simulated dense crowd, every tracker on the CPU (and the GPU
    /// when an adapter opens), scored, charted and drawn.
    Demo(demo::DemoArgs),
    /// Score tracker results against MOTChallenge ground truth (HOTA, CLEAR, Identity), exactly
    /// as TrackEval does.
    Eval(eval::EvalArgs),
    /// Run a tracker over MOTChallenge detection files, or detect and track in images or video
    /// (`--source`), and write MOTChallenge results.
    Track(Box<track::TrackArgs>),
    /// Speed benchmarks.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Detect objects in an image, a folder of images or a video with a YOLO ONNX model.
    Detect(detect::DetectArgs),
    /// Estimate the camera motion of a frame folder (ECC as StrongSORT, or phase correlation)
    /// and write it as `ecc.json`.
    Cmc(cmc::CmcArgs),
    /// Simulate a dense crowd with ground truth, detections, embeddings and camera motion,
    /// written as a MOTChallenge sequence.
    Synth(synth::SynthArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    // SAFETY: nothing before this point (argument parsing) starts a thread.
    let _runtime_dir = unsafe { runtime_dir::ensure() };
    let result = match cli.command {
        Command::Demo(args) => demo::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Track(args) => track::run(&args),
        Command::Bench(cmd) => bench::run(&cmd),
        Command::Detect(args) => detect::run(&args),
        Command::Synth(args) => synth::run(&args),
        Command::Cmc(args) => cmc::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            if let Some(stopped) = e.downcast_ref::<interrupt::Interrupted>() {
                eprintln!("{stopped}");
                return std::process::ExitCode::from(stopped.signal.exit_code());
            }
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
