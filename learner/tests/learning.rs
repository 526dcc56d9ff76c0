//! Learning outcomes on Acrobot-v1 with fixed seeds: what each agent must
//! reach, within an episode budget measured on this project's machines and
//! given some slack (the run stops as soon as the goal is met). The runs are
//! capped above their budget, so a goal met late is reported as late, and the
//! run must have stopped for its goal rather than for the episode cap.
//!
//! | agent | config | seed | goal | measured | budget |
//! |---|---|---|---|---|---|
//! | DQN | Table 1 | 1 | EMA ≥ −100 | episode 463 | 520 |
//! | TD(0)-A2C | `--preset tuned` | 1 | EMA ≥ −100 | episode 88 (82 on the portable path) | 200 |
//! | semi-gradient SARSA | Table 1 | 1 | 100-episode mean − random's ≥ 150 | +370 at 400 | 400 |
//!
//! A fixed seed's outcome depends on the CPU's floating point (the SIMD
//! kernels are chosen at run time), so each agent here is one that learns on
//! nearly every seed, and the budgets leave room for another draw. TD(0)-A2C
//! is the tuned preset's: Table 1's (512 units, or its alternative width of
//! 128) collapses to a deterministic policy on most seeds — at 128×128 it
//! reached the goal within 200 episodes on 2 of seeds 1–8 with AVX2 and 4
//! with `RLCORE_SIMD=none`, and seed 1, which this test used to run, on an
//! earlier machine but on neither path here — while the tuned preset
//! reached it on all 8 seeds on both paths, by episode 124 at the latest.

use learner::agents::AgentStats;
use learner::config::{Config, Overrides, Preset};
use learner::metrics::{EpisodeRecord, StopReason, Summary};
use learner::train::{self, Observer};
use protocol::AlgoId;

/// Keeps the per-episode records.
#[derive(Default)]
struct Keep(Vec<EpisodeRecord>);

impl Observer for Keep {
    fn episode(&mut self, r: &EpisodeRecord, _: &AgentStats) -> std::io::Result<()> {
        self.0.push(r.clone());
        Ok(())
    }
    fn summary(&mut self, _: &Summary) -> std::io::Result<()> {
        Ok(())
    }
}

fn train(overrides: Overrides) -> (Summary, Vec<EpisodeRecord>) {
    let cfg = Config::resolve(&[&overrides]).unwrap();
    let mut keep = Keep::default();
    let summary = train::run(&cfg, &mut keep).unwrap();
    (summary, keep.0)
}

#[test]
fn dqn_reaches_an_ema_of_minus_100() {
    let (s, _) = train(Overrides {
        algo: Some(AlgoId::Dqn),
        seed: Some(1),
        episodes: Some(600),
        until_ema: Some(-100.0),
        ..Overrides::default()
    });
    let reached = s.ema_reached["-100"].expect("DQN did not reach an EMA of -100 within 600 episodes");
    assert!(reached.episode <= 520, "DQN reached an EMA of -100 only at episode {} (budget 520)", reached.episode);
    assert_eq!(s.stopped, StopReason::UntilEma);
    assert_eq!(s.episodes, reached.episode, "the run stops at the episode that meets the goal");
    assert!(s.final_ema >= -100.0);
}

#[test]
fn td_a2c_reaches_an_ema_of_minus_100() {
    let (s, _) = train(Overrides {
        algo: Some(AlgoId::TdA2c),
        preset: Some(Preset::Tuned),
        seed: Some(1),
        episodes: Some(200),
        until_ema: Some(-100.0),
        ..Overrides::default()
    });
    assert!(
        s.ema_reached["-100"].is_some(),
        "TD(0)-A2C did not reach an EMA of -100 within 200 episodes (final {})",
        s.final_ema
    );
    assert_eq!(s.stopped, StopReason::UntilEma);
}

/// Mean return of `episodes` episodes of uniformly random actions.
fn random_policy_mean_return(episodes: usize) -> f64 {
    use rand::Rng as _;
    let mut env = rlcore::env::make(rlcore::env::EnvId::AcrobotV1);
    let mut rng = rlcore::rng::seeded(1);
    let mut obs = [0.0f32; 6];
    let mut total = 0.0;
    for _ in 0..episodes {
        env.reset(&mut rng, &mut obs);
        loop {
            let out = env.step(rng.random_range(0..3), &mut obs).unwrap();
            total += out.reward;
            if out.done() {
                break;
            }
        }
    }
    total / episodes as f64
}

#[test]
fn sarsa_does_clearly_better_than_a_random_policy() {
    let random = random_policy_mean_return(100);
    let (_, records) =
        train(Overrides { algo: Some(AlgoId::Sarsa), seed: Some(1), episodes: Some(400), ..Overrides::default() });
    let last100 = records[records.len() - 100..].iter().map(|r| r.ret).sum::<f64>() / 100.0;
    assert!(last100 - random >= 150.0, "SARSA's last 100 episodes average {last100}, a random policy {random}");
}
