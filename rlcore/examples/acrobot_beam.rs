//! How few steps Acrobot-v1 needs from each start state: a beam search on the
//! true dynamics, from the very start states `launcher eval --seed S` plays.
//!
//! A trained policy's greedy mean says little on its own: is −78 close to what
//! the task allows? Acrobot is deterministic once started, so a search over
//! action sequences, with the model, bounds what any policy could do from the
//! same start states. Each step keeps the `--width` states of highest total
//! mechanical energy (the swing-up must pump energy in; the goal needs the tip
//! a link's length above the pivot) among the distinct successors of the
//! last beam under all three torques, and stops at the first that reaches the
//! goal. What it finds is a plan that works, so the optimum is at least that
//! good; a wider beam can only find shorter plans or the same.
//!
//! ```text
//! cargo run --release -p rlcore --example acrobot_beam -- --width 10000 --episodes 100 --seed 1001
//! ```
//!
//! prints the plans' mean return ± std, as `launcher eval --weights F --seed
//! 1001` prints a policy's. Every plan is replayed on a fresh environment
//! from its start state before it counts.

use std::collections::HashSet;
use std::process::ExitCode;

use rlcore::env::{Acrobot, Env};
use rlcore::rng::{derive_seed, seeded};

/// The 500-step limit of Acrobot-v1.
const LIMIT: usize = 500;

/// Total mechanical energy of `[θ1, θ2, θ̇1, θ̇2]` (Gymnasium's masses 1,
/// lengths 1, centres of mass at 0.5, moments of inertia 1 about the
/// centres; heights upwards from the pivot, θ = 0 hanging down).
fn energy(s: &[f64]) -> f64 {
    let (t1, t2, d1, d2) = (s[0], s[1], s[2], s[3]);
    let w = d1 + d2; // link 2's absolute angular velocity
    let link1 = 0.5 * (0.25 + 1.0) * d1 * d1;
    let link2 = 0.5 * (d1 * d1 + 0.25 * w * w + d1 * w * t2.cos()) + 0.5 * w * w;
    let potential = 9.8 * (-0.5 * t1.cos() + (-t1.cos() - 0.5 * (t1 + t2).cos()));
    link1 + link2 + potential
}

/// The actions of the shortest plan the beam finds from `start` (at most
/// [`LIMIT`] steps; `None` if no plan within it reaches the goal).
fn plan(start: &Acrobot, width: usize) -> Option<Vec<u8>> {
    let mut obs = [0f32; 6];
    // Each entry: the environment and the actions that led to it.
    let mut beam = vec![(start.clone(), Vec::new())];
    for _ in 0..LIMIT {
        let mut next: Vec<(f64, Acrobot, Vec<u8>)> = Vec::with_capacity(beam.len() * 3);
        let mut seen = HashSet::with_capacity(beam.len() * 3);
        for (env, actions) in &beam {
            for a in 0..3u8 {
                let mut child = env.clone();
                let out = child.step(usize::from(a), &mut obs).ok()?;
                let mut path = actions.clone();
                path.push(a);
                if out.terminated {
                    return Some(path);
                }
                // Successors that agree to 1/50 rad (rad/s) are one state.
                let key: [i64; 4] = std::array::from_fn(|j| (child.state()[j] * 50.0).round() as i64);
                if !out.truncated && seen.insert(key) {
                    next.push((energy(child.state()), child, path));
                }
            }
        }
        next.sort_by(|a, b| b.0.total_cmp(&a.0));
        next.truncate(width);
        beam = next.into_iter().map(|(_, env, path)| (env, path)).collect();
    }
    None
}

/// The return of playing `actions` from `start` on a fresh copy, if it ends
/// at the goal exactly on the last action.
fn replay(start: &Acrobot, actions: &[u8]) -> Option<f64> {
    let mut env = Acrobot::new();
    let mut obs = [0f32; 6];
    env.reset_to(start.state(), &mut obs).ok()?;
    let mut ret = 0.0;
    for (i, &a) in actions.iter().enumerate() {
        let out = env.step(usize::from(a), &mut obs).ok()?;
        ret += out.reward;
        if out.terminated != (i + 1 == actions.len()) {
            return None;
        }
    }
    Some(ret)
}

struct Args {
    width: usize,
    episodes: usize,
    seed: u64,
}

fn parse() -> Result<Args, String> {
    let mut a = Args { width: 10_000, episodes: 100, seed: 1 };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let bad = |e: std::num::ParseIntError| format!("{flag} {value}: {e}");
        match flag.as_str() {
            "--width" => a.width = value.parse().map_err(bad)?,
            "--episodes" => a.episodes = value.parse().map_err(bad)?,
            "--seed" => a.seed = value.parse().map_err(bad)?,
            _ => return Err(format!("unknown flag {flag} (flags: --width W, --episodes N, --seed S)")),
        }
    }
    if a.width == 0 || a.episodes == 0 {
        return Err("--width and --episodes must be at least 1".into());
    }
    Ok(a)
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("acrobot_beam: {e}");
            return ExitCode::from(2);
        }
    };
    // The start states of `launcher eval --seed S` (SavedPolicy::evaluate).
    let mut rng = seeded(derive_seed(args.seed, "eval", 0));
    let mut obs = [0f32; 6];
    let mut returns = Vec::with_capacity(args.episodes);
    for episode in 0..args.episodes {
        let mut start = Acrobot::new();
        start.reset(&mut rng, &mut obs);
        let found = plan(&start, args.width).and_then(|p| replay(&start, &p));
        // No plan within the limit: the episode is truncated, as a policy's would be.
        let ret = found.unwrap_or(-(LIMIT as f64));
        if found.is_none() {
            eprintln!("episode {episode}: no plan reaches the goal within {LIMIT} steps");
        }
        returns.push(ret);
    }
    let n = returns.len() as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let std = (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
    let (lo, hi) = returns.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &r| (l.min(r), h.max(r)));
    println!(
        "beam width {}: {} start states of seed {}: mean return {mean:.2} ± {std:.2} (worst {lo}, best {hi})",
        args.width, args.episodes, args.seed
    );
    ExitCode::SUCCESS
}
