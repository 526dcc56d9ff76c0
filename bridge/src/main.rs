//! `bridge`: carries one run's services between this host's iceoryx2 and
//! zenoh (see the library's docs). The launcher starts it; by hand:
//!
//! - on the learner's host: `bridge home --run ID --first 2 --count 4 --listen tls/0.0.0.0:7447 --tls DIR`
//! - on a remote host: `bridge away --connect tls/HOST:7447 --tls DIR --actors 4 [--run ID] [--host NAME]`

use anyhow::Result;
use bridge::link::{Link, Side};
use bridge::realtime::Realtime;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::time::Duration;

/// Carry a run's services between this host's shared memory and zenoh (TLS with client certificates).
#[derive(Parser)]
#[command(name = "bridge", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// More log output (-v info, -vv debug); RUST_LOG overrides. Refused TLS peers are always logged.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
}

#[derive(Subcommand)]
enum Command {
    /// The learner's host: listen, assign remote hosts their actor indices, carry the run.
    Home {
        /// The run id.
        #[arg(long)]
        run: String,
        /// The first remote actor index (the number of local actors).
        #[arg(long)]
        first: usize,
        /// Remote actor indices.
        #[arg(long)]
        count: usize,
        /// Where to listen, tls/ADDR:PORT.
        #[arg(long)]
        listen: String,
        /// Directory with ca.pem, cert.pem, key.pem (deploy/two-hosts.md).
        #[arg(long, value_name = "DIR")]
        tls: PathBuf,
        /// Run the threads that send the weights under SCHED_FIFO at this priority (1-99; needs root, CAP_SYS_NICE or LimitRTPRIO): a set crosses sooner on busy cores.
        #[arg(long, value_name = "PRIO")]
        realtime: Option<u32>,
    },
    /// A remote host: connect, join, carry the run for this host's actors.
    Away {
        /// The learner's host, tls/HOST:PORT.
        #[arg(long)]
        connect: String,
        /// Directory with ca.pem, cert.pem, key.pem (deploy/two-hosts.md).
        #[arg(long, value_name = "DIR")]
        tls: PathBuf,
        /// Actors on this host.
        #[arg(long)]
        actors: usize,
        /// The run to join [default: the one run that answers].
        #[arg(long)]
        run: Option<String>,
        /// This host's name in the run [default: the hostname]; unique per host.
        #[arg(long)]
        host: Option<String>,
        /// Seconds to keep trying to join, and of silence from the learner's host before giving up.
        #[arg(long, default_value_t = 30.0)]
        silence: f64,
        /// Run the threads that receive the weights under SCHED_FIFO at this priority (1-99; needs root, CAP_SYS_NICE or LimitRTPRIO): a set reaches the actors sooner on busy cores.
        #[arg(long, value_name = "PRIO")]
        realtime: Option<u32>,
    },
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    init_logs(cli.verbose);
    bridge::signals::install();
    match run(cli.command) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bridge: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(command: Command) -> Result<()> {
    match command {
        Command::Home { run, first, count, listen, tls, realtime } => {
            let link = Link::new(Side::Listen(listen), &tls)?;
            let realtime = realtime.map(Realtime::new).transpose()?;
            let opts =
                bridge::home::HomeOptions { run, first, count, link, spec_timeout: Duration::from_secs(60), realtime };
            let c = bridge::home::run(&opts)?;
            use std::sync::atomic::Ordering::Relaxed;
            tracing::info!(
                transitions = c.transitions.load(Relaxed),
                batches = c.batches.load(Relaxed),
                episodes = c.episodes.load(Relaxed),
                weights = c.weights.load(Relaxed),
                refused = c.refused.load(Relaxed),
                cpu_s = cpu_seconds(),
                "learner's bridge done"
            );
            Ok(())
        }
        Command::Away { connect, tls, actors, run, host, silence, realtime } => {
            let link = Link::new(Side::Connect(connect), &tls)?;
            let realtime = realtime.map(Realtime::new).transpose()?;
            let Ok(silence) = Duration::try_from_secs_f64(silence) else {
                anyhow::bail!("--silence must be a positive number of seconds");
            };
            let host = host.unwrap_or_else(bridge::keys::hostname);
            let opts = bridge::away::AwayOptions { run, host, actors, link, silence };
            let session = bridge::away::connect(&opts)?;
            let joined = bridge::away::join(&session, &opts)?;
            bridge::away::run(&session, &joined, silence, realtime)?;
            tracing::info!(cpu_s = cpu_seconds(), "remote host's bridge done");
            Ok(())
        }
    }
}

/// CPU seconds (user + system) this process has used, from /proc/self/stat.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit_once(')').map_or("", |(_, r)| r).split_whitespace().collect();
    fields.get(11..13).map_or(0.0, |f| f.iter().filter_map(|v| v.parse::<f64>().ok()).sum::<f64>() / 100.0)
}

/// Logs as every binary of the project writes them, plus zenoh's refusals of
/// TLS peers (a peer without a valid client certificate), which zenoh logs
/// at debug level only.
fn init_logs(verbose: u8) {
    use iceoryx2::prelude::{LogLevel, set_log_level};
    let default = ["warn", "info", "debug", "trace"][usize::from(verbose.min(3))];
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(format!("{default},zenoh_link_tls=debug")));
    set_log_level([LogLevel::Warn, LogLevel::Info, LogLevel::Debug, LogLevel::Trace][usize::from(verbose.min(3))]);
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(true)
        .try_init();
}
