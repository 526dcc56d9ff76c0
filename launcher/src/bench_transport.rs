//! Transport rows of `launcher bench`: transitions per second that the
//! learner's inbox takes in (checked, not trained on) from two actor threads
//! publishing batches over iceoryx2, and the latency from publishing DQN's
//! weights to two actors holding them.

use actor::adder::TransitionPublisher;
use actor::weights_client::{Poll, WeightsClient};
use anyhow::Result;
use learner::broadcast::WeightsPublisher;
use learner::inbox::TransitionInbox;
use protocol::ipc::RunSpace;
use protocol::{Transition, WeightsHeader};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Transitions per second into the learner from two actors, batches of `batch`.
pub fn ingest_rate(budget: Duration, batch: usize) -> Result<f64> {
    let space = RunSpace::for_run(&format!("bench{}-ingest", std::process::id()))?;
    let result = (|| -> Result<f64> {
        let node = space.node("learner")?;
        let flows = (0..2).map(|i| space.transitions(&node, i, 2)).collect::<Result<Vec<_>, _>>()?;
        let mut inbox = TransitionInbox::new(&flows, 6, 3)?;
        inbox.drain(usize::MAX, |_| {}, |_, _| {})?;
        let stop = Arc::new(AtomicBool::new(false));
        let actors: Vec<_> = (0..2)
            .map(|i| {
                let (space, stop) = (space.clone(), stop.clone());
                std::thread::spawn(move || -> Result<()> {
                    let node = space.node(&format!("actor-{i}"))?;
                    let mut publisher = TransitionPublisher::new(&space.transitions(&node, i, 2)?, batch)?;
                    let t = Transition { obs_len: 6, action: 1, reward: -1.0, actor: i as u16, ..Default::default() };
                    while !stop.load(Ordering::Relaxed) {
                        publisher.add(t)?;
                    }
                    Ok(())
                })
            })
            .collect();
        // Warm up, then count for the budget.
        let warm = Instant::now() + Duration::from_millis(100);
        while Instant::now() < warm {
            inbox.wait(Duration::from_millis(5))?;
            inbox.drain(usize::MAX, |_| {}, |_, _| {})?;
        }
        let (start, mut n) = (Instant::now(), 0u64);
        while start.elapsed() < budget {
            inbox.wait(Duration::from_millis(5))?;
            n += inbox.drain(64, |_| {}, |_, _| {})?;
        }
        let rate = n as f64 / start.elapsed().as_secs_f64();
        stop.store(true, Ordering::Relaxed);
        // Unblock publishers waiting on a full queue, then join them.
        while !actors.iter().all(|a| a.is_finished()) {
            inbox.drain(usize::MAX, |_| {}, |_, _| {})?;
            std::thread::sleep(Duration::from_millis(1));
        }
        for a in actors {
            a.join().map_err(|_| anyhow::anyhow!("an actor thread panicked"))??;
        }
        Ok(rate)
    })();
    space.remove_leftovers();
    result
}

/// Latency (p50, p99, µs) from publishing `n_params` weights to the later of
/// two polling actors holding them, over `rounds` broadcasts.
pub fn broadcast_latency(n_params: usize, rounds: usize) -> Result<(f64, f64)> {
    let space = RunSpace::for_run(&format!("bench{}-weights", std::process::id()))?;
    let result = (|| -> Result<(f64, f64)> {
        let node = space.node("learner")?;
        let mut publisher = WeightsPublisher::new(&space.weights(&node, 2)?, n_params)?;
        let clock = Instant::now();
        let stop = Arc::new(AtomicBool::new(false));
        let receivers: Vec<_> = (0..2)
            .map(|i| {
                let (space, stop) = (space.clone(), stop.clone());
                std::thread::spawn(move || -> Result<Vec<(u64, u64)>> {
                    let node = space.node(&format!("actor-{i}"))?;
                    let mut client = WeightsClient::new(&space.weights(&node, 2)?, 7, n_params, 3)?;
                    let mut seen = Vec::new();
                    while !stop.load(Ordering::Relaxed) {
                        if let Poll::Updated(v) = client.poll()? {
                            // The version carries the publish time in ns since `clock`.
                            seen.push((v, clock.elapsed().as_nanos() as u64));
                        }
                    }
                    Ok(seen)
                })
            })
            .collect();
        std::thread::sleep(Duration::from_millis(200));
        let params = vec![0.5f32; n_params];
        for _ in 0..rounds {
            let header = WeightsHeader {
                version: clock.elapsed().as_nanos() as u64,
                layout_hash: 7,
                n_params: n_params as u32,
                algo: 3,
                ..Default::default()
            };
            publisher.publish(header, &params)?;
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(50));
        stop.store(true, Ordering::Relaxed);
        let mut per_version = std::collections::BTreeMap::<u64, u64>::new();
        for r in receivers {
            for (v, at) in r.join().map_err(|_| anyhow::anyhow!("an actor thread panicked"))?? {
                let e = per_version.entry(v).or_insert(0);
                *e = (*e).max(at - v);
            }
        }
        let mut lat: Vec<f64> = per_version.values().map(|&ns| ns as f64 / 1e3).collect();
        lat.sort_by(f64::total_cmp);
        let pick = |q: f64| lat.get(((lat.len() as f64 - 1.0) * q) as usize).copied().unwrap_or(f64::NAN);
        Ok((pick(0.5), pick(0.99)))
    })();
    space.remove_leftovers();
    result
}
