//! `proof`: the command line of proof-rs.
//!
//! Parsing is two steps, as in ripgrep: clap turns the command line into raw arguments
//! (`cmd::*::Args`), each subcommand validates them into what the library needs, then runs.

mod cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "proof",
    version,
    about = "PROOF: object-space rendering (Schneider & Claussen), in Rust"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (default: the built-in teapot) to a PNG.
    Render(cmd::render::Args),
    /// Measure frames per second and time per stage.
    Bench(cmd::bench::Args),
    /// Show a scene in a window, rendered continuously; turn it with the mouse.
    View(cmd::view::Args),
    /// Simulate the PROOF hardware cycle by cycle: cycles, stalls, processors needed; sweeps.
    Simulate(cmd::simulate::Args),
    /// Compare an image with a reference: RMSE, PSNR, SSIM, pixels off by more than N levels.
    Compare(cmd::compare::Args),
    /// Reproduce the paper's appendix (coarse and fine teapot, normalised or not) and more.
    Figures(cmd::figures::Args),
}

fn main() -> ExitCode {
    if let Some(missing) = missing_cpu_features() {
        eprintln!(
            "proof: error: this build targets x86-64-v3 and the CPU lacks {missing}; \
             rebuild without the rustflags of .cargo/config.toml"
        );
        return ExitCode::FAILURE;
    }
    keep_freed_memory();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => cmd::render::run(args),
        Command::Bench(args) => cmd::bench::run(args),
        Command::View(args) => cmd::view::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Figures(args) => cmd::figures::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("proof: error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line.
fn one_line(e: &anyhow::Error) -> String {
    e.chain()
        .map(|c| c.to_string())
        .collect::<Vec<_>>()
        .join(": ")
}

/// The CPU features the build was compiled for (see `.cargo/config.toml`) that this CPU
/// lacks, if any: checked before any other work, so such a CPU gets a message rather than an
/// illegal instruction.
fn missing_cpu_features() -> Option<String> {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        let missing: Vec<&str> = [
            ("avx2", std::arch::is_x86_feature_detected!("avx2")),
            ("fma", std::arch::is_x86_feature_detected!("fma")),
            ("bmi2", std::arch::is_x86_feature_detected!("bmi2")),
        ]
        .into_iter()
        .filter(|(_, present)| !present)
        .map(|(name, _)| name)
        .collect();
        if !missing.is_empty() {
            return Some(missing.join(", "));
        }
    }
    None
}

/// Every frame allocates and frees megabytes (the object setups, the frame buffer). By
/// default glibc maps blocks that large afresh each time and unmaps them when freed, so every
/// frame paid its memory again in page faults: about 2 600 a frame on the fine teapot, 86 k
/// over a 33-frame `proof bench`, against 5 k with these settings (`perf stat -e page-faults`),
/// and the geometry stage lost a quarter of its time to them. Blocks up to 32 MiB (glibc's
/// largest mmap threshold) now come from the heap, and up to 512 MiB of freed heap is kept.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // SAFETY: `mallopt` only sets two of the allocator's tuning parameters, with valid
    // values; it is called first in `main`, before any thread exists or allocates.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}
