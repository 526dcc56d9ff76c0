//! The configuration's tests: defaults, presets, layering, and every key's
//! range and refusals.

use super::*;

#[test]
fn table_one_defaults() {
    let q = Config::defaults(AlgoId::Sarsa);
    assert_eq!((q.lr, q.lr_decay, q.hidden.clone(), q.bias, q.epsilon), (1e-4, 0.999, vec![32], false, 0.3));
    let d = Config::defaults(AlgoId::Dqn);
    assert_eq!((d.hidden.clone(), d.memory_size, d.batch_size, d.target_period), (vec![256, 256], 10_000, 32, 200));
    assert_eq!((d.epsilon_decay, d.epsilon_decay_start, d.gamma), (0.995, 400, 0.99));
    let a = Config::defaults(AlgoId::TdA2c);
    assert_eq!(
        (a.lr, a.hidden.clone(), a.policy, a.tau, a.dropout),
        (1e-3, vec![512, 512], PolicyKind::Softmax, 1.0, 0.0)
    );
    for &algo in AlgoId::ALL {
        Config::defaults(algo).validate().unwrap();
    }
}

#[test]
fn a_preset_sets_the_defaults_and_later_layers_still_win() {
    for &algo in AlgoId::ALL {
        Config::tuned(algo).validate().unwrap();
    }
    let file: Overrides = toml::from_str("algo = \"dqn\"\npreset = \"tuned\"").unwrap();
    let flags = Overrides { batch_size: Some(16), ..Overrides::default() };
    let cfg = Config::resolve(&[&file, &flags]).unwrap();
    assert_eq!((cfg.hidden.clone(), cfg.target_period, cfg.batch_size), (vec![64, 64], 250, 16));
    let table1 = Config::resolve(&[&Overrides { algo: Some(AlgoId::Dqn), ..Overrides::default() }]).unwrap();
    assert_eq!(table1, Config::defaults(AlgoId::Dqn));
    assert!(toml::from_str::<Overrides>("preset = \"fast\"").is_err());
}

#[test]
fn the_tuned_preset_of_dqn_on_cartpole_is_its_own_and_flags_still_win() {
    let file: Overrides = toml::from_str("algo = \"dqn\"\npreset = \"tuned\"\nenv = \"gym:CartPole-v1\"").unwrap();
    let cfg = Config::resolve(&[&file]).unwrap();
    assert_eq!(
        (cfg.hidden.clone(), cfg.target_period, cfg.memory_size, cfg.updates_per_step, cfg.lr_decay, cfg.bias),
        (vec![256, 256], 128, 100_000, 0.5, 0.997, true)
    );
    assert_eq!((cfg.epsilon, cfg.epsilon_decay, cfg.epsilon_decay_start), (1.0, 0.97, 0));
    let flags = Overrides { target_period: Some(250), ..Overrides::default() };
    assert_eq!(Config::resolve(&[&file, &flags]).unwrap().target_period, 250);
    // Another env, another algorithm or Table 1: no CartPole settings.
    let other: Overrides = toml::from_str("algo = \"dqn\"\npreset = \"tuned\"\nenv = \"gym:Acrobot-v1\"").unwrap();
    assert_eq!(Config::resolve(&[&other]).unwrap().hidden, vec![64, 64]);
    let a2c = Overrides { algo: Some(AlgoId::TdA2c), ..Overrides::default() };
    assert_eq!(Config::resolve(&[&file, &a2c]).unwrap().hidden, vec![64]);
    let table1 = Overrides { preset: Some(Preset::Table1), ..Overrides::default() };
    assert_eq!(Config::resolve(&[&file, &table1]).unwrap().target_period, 200);
    Config::tuned_for(AlgoId::Dqn, &"gym:CartPole-v1".parse().unwrap()).unwrap().validate().unwrap();
}

#[test]
fn layers_apply_in_order() {
    let file: Overrides = toml::from_str("algo = \"td-a2c\"\nhidden = [32, 32]\nlr = 0.01\nshared_net = true").unwrap();
    let flags = Overrides { lr: Some(0.002), until_ema: Some(-75.0), ..Overrides::default() };
    let cfg = Config::resolve(&[&file, &flags]).unwrap();
    assert_eq!(cfg.algo, AlgoId::TdA2c);
    assert_eq!(cfg.hidden, vec![32, 32]);
    assert_eq!(cfg.lr, 0.002);
    assert!(cfg.shared_net);
    assert_eq!(cfg.until_ema, Some(-75.0));
}

#[test]
fn a_bad_key_or_value_is_a_clear_error() {
    let err = toml::from_str::<Overrides>("algo = \"dqn\"\nlearning_rate = 0.1").unwrap_err().to_string();
    assert!(err.contains("unknown field `learning_rate`"), "{err}");
    let err = toml::from_str::<Overrides>("algo = \"trpo\"").unwrap_err().to_string();
    assert!(err.contains("unknown variant `trpo`"), "{err}");
    let err = toml::from_str::<Overrides>("batch_size = -3").unwrap_err().to_string();
    assert!(err.contains("batch_size"), "{err}");
    let bad = Overrides { algo: Some(AlgoId::Dqn), gamma: Some(1.5), ..Overrides::default() };
    let err = Config::resolve(&[&bad]).unwrap_err();
    assert_eq!(err.to_string(), "invalid gamma = 1.5: expected in [0, 1]");
    assert_eq!(Config::resolve(&[&Overrides::default()]).unwrap_err(), ConfigError::NoAlgorithm);
    let bad = Overrides { algo: Some(AlgoId::Dqn), learning_starts: Some(20_000), ..Overrides::default() };
    assert!(matches!(Config::resolve(&[&bad]), Err(ConfigError::Invalid { key: "learning_starts", .. })));
}

#[test]
fn the_stronger_dqn_flags_are_refused_where_they_do_nothing() {
    let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
    let dqn = Overrides { algo: Some(AlgoId::Dqn), ..Overrides::default() };
    let all = Overrides {
        double: Some(true),
        dueling: Some(true),
        n_step: Some(3),
        prioritized: Some(true),
        per_alpha: Some(0.5),
        per_beta: Some(0.6),
        per_beta_steps: Some(5000),
        per_eps: Some(1e-3),
        ..dqn.clone()
    };
    let cfg = resolve(&all).unwrap();
    assert!(cfg.double && cfg.dueling && cfg.prioritized);
    assert_eq!((cfg.n_step, cfg.per_alpha, cfg.per_beta, cfg.per_beta_steps, cfg.per_eps), (3, 0.5, 0.6, 5000, 1e-3));
    let err = |o: Overrides| resolve(&o).unwrap_err().to_string();
    let e = err(Overrides { algo: Some(AlgoId::Q), n_step: Some(3), ..Overrides::default() });
    assert!(e.starts_with("--n-step does nothing with --algo q"), "{e}");
    let e = err(Overrides { algo: Some(AlgoId::DqnSarsa), double: Some(true), ..Overrides::default() });
    assert!(e.starts_with("--double does nothing with --algo dqn-sarsa"), "{e}");
    let e = err(Overrides { double: Some(true), target_period: Some(1), ..dqn.clone() });
    assert!(e.contains("--double does nothing") && e.contains("--target-period 1"), "{e}");
    let e = err(Overrides { per_beta: Some(0.5), ..dqn.clone() });
    assert!(e.starts_with("--per-beta does nothing with --algo dqn: replay is not --prioritized"), "{e}");
    let e = err(Overrides { n_step: Some(0), ..dqn.clone() });
    assert_eq!(e, "invalid n_step = 0: expected from 1 to 255");
    let e = err(Overrides { n_step: Some(256), ..dqn.clone() });
    assert_eq!(e, "invalid n_step = 256: expected from 1 to 255");
    let e = err(Overrides { prioritized: Some(true), per_alpha: Some(1.5), ..dqn.clone() });
    assert_eq!(e, "invalid per_alpha = 1.5: expected in [0, 1]");
    let e = err(Overrides { prioritized: Some(true), per_eps: Some(0.0), ..dqn.clone() });
    assert_eq!(e, "invalid per_eps = 0: expected a positive number");
    // A config written before these keys existed still reads, with each off.
    let old = toml::to_string(&Config::defaults(AlgoId::Dqn)).unwrap();
    let old: String =
        old.lines().filter(|l| !l.starts_with("double ") && !l.starts_with("n_step ")).collect::<Vec<_>>().join("\n");
    let back: Config = toml::from_str(&old).unwrap();
    assert_eq!((back.double, back.n_step), (false, 1));
}

#[test]
fn tuned_plus_is_the_tuned_dqn_with_the_parts_that_helped_and_dqn_only() {
    let o = Overrides { algo: Some(AlgoId::Dqn), preset: Some(Preset::TunedPlus), ..Overrides::default() };
    let cfg = Config::resolve(&[&o]).unwrap();
    let tuned = Config::tuned(AlgoId::Dqn);
    assert_eq!((cfg.n_step, cfg.double, cfg.dueling, cfg.prioritized), (3, true, true, false));
    assert_eq!((cfg.lr_decay, cfg.batch_size), (0.998, 128));
    let undone = Config { n_step: 1, double: false, dueling: false, lr_decay: 1.0, batch_size: 64, ..cfg.clone() };
    assert_eq!(undone, tuned);
    assert_eq!("tuned-plus".parse::<Preset>(), Ok(Preset::TunedPlus));
    let e = Config::resolve(&[&Overrides { algo: Some(AlgoId::TdA2c), ..o }]).unwrap_err().to_string();
    assert!(e.starts_with("invalid preset = tuned-plus with algo td-a2c"), "{e}");
}

#[test]
fn a_missing_file_names_the_path() {
    let err = Overrides::from_toml_file(std::path::Path::new("/nonexistent/x.toml")).unwrap_err().to_string();
    assert!(err.starts_with("cannot read config file /nonexistent/x.toml"), "{err}");
}

#[test]
fn a_gym_env_takes_its_sizes_from_the_launcher_and_defaults_to_biases() {
    let file: Overrides = toml::from_str("algo = \"dqn\"\nenv = \"gym:CartPole-v1\"").unwrap();
    let cfg = Config::resolve(&[&file]).unwrap();
    assert_eq!((cfg.env.as_str(), cfg.bias), ("gym:CartPole-v1", true));
    let err = cfg.env_shape().unwrap_err().to_string();
    assert!(err.contains("start the run with `launcher --env gym:CartPole-v1 --actors N`"), "{err}");
    assert!(cfg.builtin_env().unwrap_err().to_string().contains("stepped by Python actors only"));
    let no_bias = Overrides { bias: Some(false), ..Overrides::default() };
    assert!(!Config::resolve(&[&file, &no_bias]).unwrap().bias);
    // What the launcher writes after `rl_actor describe`, read back as the learner reads it.
    let described = Config { obs_dim: Some(4), n_actions: Some(2), ..cfg };
    let text = toml::to_string(&described).unwrap();
    let back = Config::resolve(&[&toml::from_str::<Overrides>(&text).unwrap()]).unwrap();
    assert_eq!((back.env_shape(), &back), (Ok((4, 2)), &described));
}

#[test]
fn sizes_that_do_not_fit_are_refused() {
    let gym = |extra: &str| {
        let text = format!("algo = \"dqn\"\nenv = \"gym:Foo-v0\"\n{extra}");
        Config::resolve(&[&toml::from_str::<Overrides>(&text).unwrap()])
    };
    let err = gym("obs_dim = 1025\nn_actions = 2").unwrap_err().to_string();
    assert_eq!(err, "gym:Foo-v0 has 1025 observation values; a transition carries at most 1024 (protocol::OBS_MAX)");
    assert!(gym("obs_dim = 1024\nn_actions = 256").is_ok(), "the largest a transition carries");
    assert!(matches!(gym("obs_dim = 4\nn_actions = 257"), Err(ConfigError::Invalid { key: "n_actions", .. })));
    assert!(matches!(gym("obs_dim = 0\nn_actions = 2"), Err(ConfigError::ObsTooLarge { obs_dim: 0, .. })));
    assert!(matches!(gym("obs_dim = 4\nn_actions = 0"), Err(ConfigError::Invalid { key: "n_actions", .. })));
    let builtin: Overrides = toml::from_str("algo = \"dqn\"\nobs_dim = 6").unwrap();
    let err = Config::resolve(&[&builtin]).unwrap_err().to_string();
    assert!(err.starts_with("invalid obs_dim = 6: expected unset: a built-in environment"), "{err}");
}

// Actors that never hurt learning
#[test]
fn pg_clip_is_mc_a2c_s_by_default_and_refused_where_it_does_nothing() {
    let algo = |a: AlgoId| Overrides { algo: Some(a), preset: Some(Preset::Tuned), ..Overrides::default() };
    let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
    assert_eq!(resolve(&algo(AlgoId::McA2c)).unwrap().pg_clip, 0.2);
    assert_eq!(resolve(&algo(AlgoId::Reinforce)).unwrap().pg_clip, 0.0);
    let set = |a: AlgoId, eps: f32| resolve(&Overrides { pg_clip: Some(eps), ..algo(a) });
    assert_eq!(set(AlgoId::Reinforce, 0.1).unwrap().pg_clip, 0.1);
    let e = set(AlgoId::TdA2c, 0.1).unwrap_err().to_string();
    assert!(e.starts_with("--pg-clip does nothing with --algo td-a2c"), "{e}");
    let e = set(AlgoId::McA2c, -0.1).unwrap_err().to_string();
    assert_eq!(e, "invalid pg_clip = -0.1: expected ≥ 0 (0: none)");
    assert!(set(AlgoId::McA2c, f32::NAN).is_err());
    // A config written before the key existed still reads, with no trust region.
    let old = toml::to_string(&Config::tuned(AlgoId::McA2c)).unwrap();
    let old: String = old.lines().filter(|l| !l.starts_with("pg_clip ")).collect::<Vec<_>>().join("\n");
    assert_eq!(toml::from_str::<Config>(&old).unwrap().pg_clip, 0.0);
}

/// REINFORCE's batch of episodes: 4 in the tuned preset, 1 in Table 1
/// and the report's code; refused for every other agent and out of
/// [1, 1000]; a config written before the key existed reads with 1.
#[test]
fn batch_episodes_is_tuned_reinforce_s_and_refused_where_it_does_nothing() {
    let algo = |a: AlgoId, p: Preset| Overrides { algo: Some(a), preset: Some(p), ..Overrides::default() };
    let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
    assert_eq!(resolve(&algo(AlgoId::Reinforce, Preset::Tuned)).unwrap().batch_episodes, 4);
    for p in [Preset::Table1, Preset::ReportCode] {
        assert_eq!(resolve(&algo(AlgoId::Reinforce, p)).unwrap().batch_episodes, 1, "{p:?}");
    }
    let tuned = Config::tuned(AlgoId::Reinforce);
    assert_eq!((tuned.hidden.clone(), tuned.lr, tuned.normalize_returns), (vec![64], 5e-3, true));
    for &a in AlgoId::ALL {
        assert!(a == AlgoId::Reinforce || Config::tuned(a).batch_episodes == 1, "{a:?}");
    }
    let set = |a: AlgoId, k: usize| resolve(&Overrides { batch_episodes: Some(k), ..algo(a, Preset::Tuned) });
    assert_eq!(set(AlgoId::Reinforce, 8).unwrap().batch_episodes, 8);
    let e = set(AlgoId::McA2c, 4).unwrap_err().to_string();
    assert!(e.starts_with("--batch-episodes does nothing with --algo mc-a2c"), "{e}");
    let e = set(AlgoId::Reinforce, 0).unwrap_err().to_string();
    assert_eq!(e, "invalid batch_episodes = 0: expected from 1 to 1000");
    let old = toml::to_string(&Config::tuned(AlgoId::Reinforce)).unwrap();
    let old: String = old.lines().filter(|l| !l.starts_with("batch_episodes ")).collect::<Vec<_>>().join("\n");
    assert_eq!(toml::from_str::<Config>(&old).unwrap().batch_episodes, 1);
}

/// The report's future work: `--lambda` for td-lambda-a2c only and in
/// [0, 1]; `--l1`/`--l2` for every agent, positive; the report's code has
/// no TD(λ)-A2C; a config written before these keys reads with them off.
#[test]
fn the_td_lambda_and_penalty_keys_are_checked() {
    let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
    let tdl = Overrides { algo: Some(AlgoId::TdLambdaA2c), ..Overrides::default() };
    let cfg = resolve(&Overrides { lambda: Some(0.5), l2: Some(1e-3), ..tdl.clone() }).unwrap();
    assert_eq!((cfg.lambda, cfg.l1, cfg.l2, cfg.hidden.clone()), (0.5, None, Some(1e-3), vec![512, 512]));
    assert_eq!(Config::defaults(AlgoId::TdLambdaA2c).lambda, 0.9);
    let err = |o: Overrides| resolve(&o).unwrap_err().to_string();
    let e = err(Overrides { algo: Some(AlgoId::TdA2c), lambda: Some(0.5), ..Overrides::default() });
    assert!(e.starts_with("--lambda does nothing with --algo td-a2c"), "{e}");
    assert_eq!(err(Overrides { lambda: Some(1.5), ..tdl.clone() }), "invalid lambda = 1.5: expected in [0, 1]");
    for algo in [AlgoId::Dqn, AlgoId::Reinforce, AlgoId::Ppo] {
        let o = Overrides { algo: Some(algo), l1: Some(1e-4), l2: Some(1e-3), ..Overrides::default() };
        assert_eq!(resolve(&o).unwrap().l1, Some(1e-4), "{algo}");
    }
    for (l1, l2, key) in [(Some(0.0), None, "l1"), (None, Some(-1e-3), "l2"), (Some(f32::NAN), None, "l1")] {
        let e = err(Overrides { l1, l2, ..tdl.clone() });
        assert!(e.starts_with(&format!("invalid {key} = ")) && e.contains("a positive number"), "{e}");
    }
    let e = err(Overrides { preset: Some(Preset::ReportCode), ..tdl.clone() });
    assert!(e.starts_with("invalid preset = report-code with algo td-lambda-a2c"), "{e}");
    let e = err(Overrides { shared_net: Some(true), ..tdl });
    assert!(e.starts_with("invalid shared_net = true"), "{e}");
    let old = toml::to_string(&Config::defaults(AlgoId::McA2c)).unwrap();
    let old: String = old.lines().filter(|l| !l.starts_with("lambda ")).collect::<Vec<_>>().join("\n");
    let back: Config = toml::from_str(&old).unwrap();
    assert_eq!(back, Config::defaults(AlgoId::McA2c));
}

#[test]
fn a_built_in_config_serialises_as_before() {
    let text = toml::to_string(&Config::defaults(AlgoId::Dqn)).unwrap();
    assert!(text.contains("env = \"acrobot-v1\"") && !text.contains("obs_dim") && !text.contains("n_actions"));
    assert!(!Config::defaults(AlgoId::Dqn).bias);
}

// The stronger DQN's final policy
#[test]
fn the_final_policy_keys_are_dqns_and_in_range() {
    let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
    let dqn = Overrides { algo: Some(AlgoId::Dqn), ..Overrides::default() };
    let cfg = resolve(&dqn).unwrap();
    assert_eq!((cfg.target_tau, cfg.policy_ema), (1.0, 0.0), "off by default");
    let cfg = resolve(&Overrides { target_tau: Some(0.05), policy_ema: Some(1e-4), ..dqn.clone() }).unwrap();
    assert_eq!((cfg.target_tau, cfg.policy_ema), (0.05, 1e-4));
    let err = |o: Overrides| resolve(&o).unwrap_err().to_string();
    let e = err(Overrides { algo: Some(AlgoId::Q), target_tau: Some(0.5), ..Overrides::default() });
    assert!(e.starts_with("--target-tau does nothing with --algo q"), "{e}");
    let e = err(Overrides { algo: Some(AlgoId::TdA2c), policy_ema: Some(0.01), ..Overrides::default() });
    assert!(e.starts_with("--policy-ema does nothing with --algo td-a2c"), "{e}");
    let e = err(Overrides { target_tau: Some(0.5), target_period: Some(1), ..dqn.clone() });
    assert!(e.contains("--target-tau does nothing") && e.contains("--target-period 1"), "{e}");
    assert_eq!(
        err(Overrides { target_tau: Some(0.0), ..dqn.clone() }),
        "invalid target_tau = 0: expected in (0, 1] (1: hard copies)"
    );
    assert!(err(Overrides { target_tau: Some(f32::NAN), ..dqn.clone() }).starts_with("invalid target_tau = NaN"));
    assert_eq!(
        err(Overrides { policy_ema: Some(1.0), ..dqn.clone() }),
        "invalid policy_ema = 1: expected in [0, 1) (0: off)"
    );
    assert!(err(Overrides { policy_ema: Some(-0.1), ..dqn.clone() }).starts_with("invalid policy_ema = -0.1"));
    // A config file written before these keys existed reads with both off.
    let text = toml::to_string(&Config::defaults(AlgoId::Dqn)).unwrap();
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("target_tau") && !l.starts_with("policy_ema"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(old, text);
    let back: Config = toml::from_str(&old).unwrap();
    assert_eq!((back.target_tau, back.policy_ema), (1.0, 0.0));
}

// QR-DQN (issue 14)
#[test]
fn quantiles_are_dqns_without_dueling_heads_and_an_older_config_reads_without_them() {
    let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
    let dqn = Overrides { algo: Some(AlgoId::Dqn), ..Overrides::default() };
    assert_eq!(resolve(&dqn).unwrap().quantiles, 0, "off by default");
    assert_eq!(resolve(&Overrides { quantiles: Some(25), ..dqn.clone() }).unwrap().quantiles, 25);
    let err = |o: Overrides| resolve(&o).unwrap_err().to_string();
    let e = err(Overrides { algo: Some(AlgoId::Sarsa), quantiles: Some(5), ..Overrides::default() });
    assert!(e.contains("quantiles"), "{e}");
    let e = err(Overrides { dueling: Some(true), quantiles: Some(5), ..dqn.clone() });
    assert!(e.contains("not with dueling heads"), "{e}");
    let e = err(Overrides { quantiles: Some(257), ..dqn.clone() });
    assert!(e.starts_with("invalid quantiles = 257"), "{e}");
    let text = toml::to_string(&Config::defaults(AlgoId::Dqn)).unwrap();
    let old: String = text.lines().filter(|l| !l.starts_with("quantiles")).map(|l| format!("{l}\n")).collect();
    assert_ne!(old, text);
    assert_eq!(toml::from_str::<Config>(&old).unwrap().quantiles, 0);
}

#[test]
fn the_exploration_schedules_are_off_by_default_and_an_older_config_still_reads() {
    let cfg = Config::defaults(AlgoId::Sarsa);
    assert_eq!((cfg.tau_decay, cfg.tau_min, cfg.vdbe_sigma), (1.0, 0.0, None));
    let old = toml::to_string(&cfg).unwrap();
    let old: String = old
        .lines()
        .filter(|l| !l.starts_with("tau_decay ") && !l.starts_with("tau_min "))
        .collect::<Vec<_>>()
        .join("\n");
    assert_eq!(toml::from_str::<Config>(&old).unwrap(), cfg);
    let on = |text: &str| Config::resolve(&[&toml::from_str::<Overrides>(text).unwrap()]);
    let cfg = on("algo = \"dqn\"\npolicy = \"softmax\"\ntau = 2.0\ntau_decay = 0.9\ntau_min = 0.2").unwrap();
    assert_eq!((cfg.tau, cfg.tau_decay, cfg.tau_min), (2.0, 0.9, 0.2));
    assert_eq!(on("algo = \"q\"\nvdbe_sigma = 0.5").unwrap().vdbe_sigma, Some(0.5));
    let err = on("algo = \"q\"\npolicy = \"softmax\"\ntau = 1.0\ntau_decay = 0.9\ntau_min = 2.0").unwrap_err();
    assert_eq!(err.to_string(), "invalid tau_min = 2: expected from 0 to tau");
    assert!(matches!(on("algo = \"mc-a2c\"\ntau_decay = 0.9"), Err(ConfigError::Invalid { key: "tau_decay", .. })));
    assert!(matches!(on("algo = \"dqn\"\nvdbe_sigma = -1.0"), Err(ConfigError::Invalid { key: "vdbe_sigma", .. })));
}

#[test]
fn a_ppo_minibatch_larger_than_its_rollout_is_refused() {
    let ppo = |minibatch| Overrides {
        algo: Some(AlgoId::Ppo),
        n_steps: Some(32),
        n_envs: Some(8),
        minibatch: Some(minibatch),
        ..Overrides::default()
    };
    assert_eq!(Config::resolve(&[&ppo(256)]).map(|c| c.minibatch), Ok(256), "a whole rollout of 32 × 8 is one");
    let err = Config::resolve(&[&ppo(257)]).unwrap_err().to_string();
    assert!(err.starts_with("invalid minibatch = 257: expected at most a rollout, n_steps × n_envs"), "{err}");
}
