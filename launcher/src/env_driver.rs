//! A JSON-lines driver around one environment, so that tools in other
//! languages (golden-data checks, visualisers) can step the Rust port.
//!
//! Protocol: one JSON object per input line, exactly one JSON line answered
//! per non-blank input line (flushed at once); blank lines are ignored and
//! end of input ends the session.
//!
//! | request | answer |
//! |---|---|
//! | `{"cmd":"reset","seed":7}` | `{"obs":[...],"state":[...]}`, start state from `seeded(derive_seed(7, "env", 0))`, the first start state of a training run with `--seed 7`; later plain resets continue that stream |
//! | `{"cmd":"reset","state":[...]}` | same, starting exactly from the given physical state (Acrobot `[θ1, θ2, θ̇1, θ̇2]`, MountainCar `[position, velocity]`) |
//! | `{"cmd":"reset"}` | same, next start state from the driver's stream (at start the stream of seed 0, i.e. as `"seed":0`) |
//! | `{"cmd":"step","action":2}` | `{"obs":[...],"reward":-1.0,"terminated":false,"truncated":false,"state":[...]}` |
//! | anything invalid | `{"error":"<message>"}` |
//!
//! Observations are written as the exact values of their `f32`s, states in
//! full `f64` precision (shortest round-trip decimal). Unknown fields are
//! errors, and so is a field given twice. No non-finite value is ever answered (JSON cannot carry one): a
//! `reset` to a state whose observation overflows an `f32`, or a step that
//! leaves the finite numbers, is an error, and only a reset comes after it.
//!
//! Requests are read by serde_json with its `float_roundtrip` feature (set
//! in the workspace `Cargo.toml`): without it serde_json may read a decimal
//! one ulp off, and a state given to `reset` must be taken exactly.

use std::io::{self, BufRead, Write};

use serde::Serialize;
use serde_json::{Map, Value};

use rlcore::env::EnvId;
use rlcore::env::{Env, make};
use rlcore::rng::{Rng, derive_seed, seeded};

/// Counts of what a [`run`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriverStats {
    /// Non-blank input lines (each got one answer).
    pub requests: u64,
    /// Requests answered with an error.
    pub errors: u64,
    /// Successful resets.
    pub resets: u64,
    /// Successful steps.
    pub steps: u64,
}

/// Serve the protocol in the module docs for environment `id`, reading
/// requests from `input` and writing answers to `output` until end of input.
///
/// # Errors
/// Only I/O errors of `input` or `output`; bad requests are answered with an
/// error object and the session goes on.
pub fn run<R: BufRead, W: Write>(id: EnvId, mut input: R, mut output: W) -> io::Result<DriverStats> {
    let env = make(id);
    let mut driver = Driver {
        obs: vec![0.0; env.obs_dim()],
        env,
        rng: seeded(derive_seed(0, "env", 0)),
        stats: DriverStats::default(),
        unusable: false,
    };
    let mut line = Vec::new();
    loop {
        line.clear();
        if input.read_until(b'\n', &mut line)? == 0 {
            break;
        }
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        driver.stats.requests += 1;
        let answer = match Request::parse(&line).and_then(|r| driver.answer(r)) {
            Ok(json) => json,
            Err(message) => {
                driver.stats.errors += 1;
                serde_json::to_string(&ErrorReply { error: &message })?
            }
        };
        output.write_all(answer.as_bytes())?;
        output.write_all(b"\n")?;
        output.flush()?;
    }
    Ok(driver.stats)
}

/// A well-formed request.
enum Request {
    /// `reset`, from the given start.
    Reset(Start),
    /// `step` with this action (not yet checked against the environment).
    Step(usize),
}

/// Where a `reset` starts.
enum Start {
    /// The next start state of the driver's stream.
    Stream,
    /// The first start state of a fresh stream for this seed.
    Seed(u64),
    /// Exactly this physical state (length and finiteness not yet checked).
    State(Vec<f64>),
}

impl Request {
    /// Read one request line, or say what is wrong with it.
    fn parse(line: &[u8]) -> Result<Self, String> {
        let text = std::str::from_utf8(line).map_err(|_| "the line is not valid UTF-8".to_string())?;
        let value: Value = serde_json::from_str(text).map_err(|e| format!("malformed JSON: {e}"))?;
        let Value::Object(obj) = value else {
            return Err(format!("expected a JSON object, got {}", describe(&value)));
        };
        // serde_json's Map keeps the last of two equal keys; a request that
        // says two things is refused instead.
        serde_json::from_str::<DistinctKeys>(text).map_err(|e| e.to_string())?;
        match obj.get("cmd") {
            None => Err("missing \"cmd\" (expected \"reset\" or \"step\")".to_string()),
            Some(Value::String(cmd)) if cmd == "reset" => {
                check_fields(&obj, "reset", &["cmd", "seed", "state"])?;
                parse_start(obj.get("seed"), obj.get("state")).map(Self::Reset)
            }
            Some(Value::String(cmd)) if cmd == "step" => {
                check_fields(&obj, "step", &["cmd", "action"])?;
                parse_action(obj.get("action")).map(Self::Step)
            }
            Some(other) => Err(format!("unknown command {} (expected \"reset\" or \"step\")", describe(other))),
        }
    }
}

/// A JSON object's check that no key comes twice (its values are skipped).
struct DistinctKeys;

impl<'de> serde::Deserialize<'de> for DistinctKeys {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Keys;
        impl<'de> serde::de::Visitor<'de> for Keys {
            type Value = DistinctKeys;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<DistinctKeys, A::Error> {
                let mut seen: Vec<String> = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    if seen.contains(&key) {
                        return Err(serde::de::Error::custom(format!("field {key:?} is given twice")));
                    }
                    map.next_value::<serde::de::IgnoredAny>()?;
                    seen.push(key);
                }
                Ok(DistinctKeys)
            }
        }
        d.deserialize_map(Keys)
    }
}

/// The start of a `reset` from its `"seed"` and `"state"` fields.
fn parse_start(seed: Option<&Value>, state: Option<&Value>) -> Result<Start, String> {
    match (seed, state) {
        (Some(_), Some(_)) => Err("give \"seed\" or \"state\", not both".to_string()),
        (Some(seed), None) => seed
            .as_u64()
            .map(Start::Seed)
            .ok_or_else(|| format!("\"seed\" must be a non-negative integer below 2^64, got {}", describe(seed))),
        (None, Some(Value::Array(items))) => items
            .iter()
            .map(|v| v.as_f64().ok_or_else(|| format!("\"state\" must contain only numbers, got {}", describe(v))))
            .collect::<Result<_, _>>()
            .map(Start::State),
        (None, Some(state)) => Err(format!("\"state\" must be an array of numbers, got {}", describe(state))),
        (None, None) => Ok(Start::Stream),
    }
}

/// The action of a `step` from its `"action"` field.
fn parse_action(action: Option<&Value>) -> Result<usize, String> {
    let action = action.ok_or_else(|| "missing \"action\"".to_string())?;
    action
        .as_u64()
        .and_then(|a| usize::try_from(a).ok())
        .ok_or_else(|| format!("\"action\" must be a non-negative integer, got {}", describe(action)))
}

/// No fields but `allowed` in a `cmd` request.
fn check_fields(obj: &Map<String, Value>, cmd: &str, allowed: &[&str]) -> Result<(), String> {
    match obj.keys().find(|k| !allowed.contains(&k.as_str())) {
        Some(k) => Err(format!("unknown field {k:?} for \"{cmd}\" (allowed: {})", allowed.join(", "))),
        None => Ok(()),
    }
}

/// `v` as a short description for error messages.
fn describe(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 { format!("{}...", s.chars().take(40).collect::<String>()) } else { s }
}

#[derive(Serialize)]
struct ResetReply<'a> {
    obs: Vec<f64>,
    state: &'a [f64],
}

#[derive(Serialize)]
struct StepReply<'a> {
    obs: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    state: &'a [f64],
}

#[derive(Serialize)]
struct ErrorReply<'a> {
    error: &'a str,
}

struct Driver {
    env: Box<dyn Env>,
    rng: Rng,
    obs: Vec<f32>,
    stats: DriverStats,
    /// The state is not one to step from (a refused `reset` to a state, or a
    /// step that left the numbers): only a reset helps.
    unusable: bool,
}

impl Driver {
    /// The observation as the exact `f64` values of its `f32`s.
    fn obs_f64(&self) -> Vec<f64> {
        self.obs.iter().map(|&x| f64::from(x)).collect()
    }

    /// The observation and state are finite numbers.
    fn finite(&self) -> bool {
        self.obs.iter().all(|x| x.is_finite()) && self.env.state().iter().all(|x| x.is_finite())
    }

    /// Carry out `request`, returning the answer line.
    fn answer(&mut self, request: Request) -> Result<String, String> {
        let json = match request {
            Request::Reset(start) => {
                match start {
                    Start::Stream => self.env.reset(&mut self.rng, &mut self.obs),
                    Start::Seed(seed) => {
                        self.rng = seeded(derive_seed(seed, "env", 0));
                        self.env.reset(&mut self.rng, &mut self.obs);
                    }
                    Start::State(state) => {
                        self.unusable = true;
                        self.env.reset_to(&state, &mut self.obs).map_err(|e| e.to_string())?;
                        if !self.finite() {
                            return Err(format!(
                                "state {state:?} gives observations beyond what an f32 holds; reset to another"
                            ));
                        }
                    }
                }
                self.unusable = false;
                self.stats.resets += 1;
                serde_json::to_string(&ResetReply { obs: self.obs_f64(), state: self.env.state() })
            }
            Request::Step(action) => {
                if self.unusable {
                    return Err("the last reset or step was refused: reset first".into());
                }
                let outcome = self.env.step(action, &mut self.obs).map_err(|e| e.to_string())?;
                if !self.finite() || !outcome.reward.is_finite() {
                    self.unusable = true;
                    return Err("the step left the numbers (a non-finite state); reset first".into());
                }
                self.stats.steps += 1;
                serde_json::to_string(&StepReply {
                    obs: self.obs_f64(),
                    reward: outcome.reward,
                    terminated: outcome.terminated,
                    truncated: outcome.truncated,
                    state: self.env.state(),
                })
            }
        };
        json.map_err(|e| format!("cannot encode the answer: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rlcore::env::{Acrobot, MountainCar};

    /// Run the driver on `input`, returning the parsed answers and the stats.
    fn drive(id: EnvId, input: &[u8]) -> (Vec<Value>, DriverStats) {
        let mut out = Vec::new();
        let stats = run(id, input, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let answers = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        (answers, stats)
    }

    fn floats(v: &Value) -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    }

    fn error_of(v: &Value) -> &str {
        v.get("error").and_then(Value::as_str).unwrap_or_else(|| panic!("expected an error, got {v}"))
    }

    #[test]
    fn seeded_reset_matches_a_training_run() {
        let (a, _) = drive(EnvId::AcrobotV1, b"{\"cmd\":\"reset\",\"seed\":7}\n{\"cmd\":\"reset\"}\n");
        let mut env = Acrobot::new();
        let mut rng = seeded(derive_seed(7, "env", 0));
        let mut obs = [0.0f32; 6];
        env.reset(&mut rng, &mut obs);
        assert_eq!(floats(&a[0]["state"]), env.state());
        let want: Vec<f64> = obs.iter().map(|&x| f64::from(x)).collect();
        assert_eq!(floats(&a[0]["obs"]), want);
        // A plain reset continues the same stream, like a second episode.
        env.reset(&mut rng, &mut obs);
        assert_eq!(floats(&a[1]["state"]), env.state());
    }

    #[test]
    fn plain_reset_starts_from_the_stream_of_seed_zero() {
        let (a, _) =
            drive(EnvId::MountainCarV0, b"{\"cmd\":\"reset\"}\n{\"cmd\":\"reset\"}\n{\"cmd\":\"reset\",\"seed\":0}\n");
        assert_eq!(a[0], a[2]);
        assert_ne!(a[0], a[1]);
        let s = floats(&a[0]["state"]);
        assert!((-0.6..-0.4).contains(&s[0]) && s[1] == 0.0);
    }

    /// A state whose observation overflows an f32 is refused, and nothing
    /// steps from it until a reset: no NaN is ever answered.
    #[test]
    fn a_state_beyond_the_numbers_is_refused_until_a_reset() {
        let input = b"{\"cmd\":\"reset\",\"state\":[0,0,1e308,0]}\n{\"cmd\":\"step\",\"action\":0}\n{\"cmd\":\"reset\",\"seed\":1}\n{\"cmd\":\"step\",\"action\":0}\n";
        let (a, _) = drive(EnvId::AcrobotV1, input);
        assert!(error_of(&a[0]).contains("beyond what an f32 holds"), "{}", a[0]);
        assert!(error_of(&a[1]).contains("reset first"), "{}", a[1]);
        assert_eq!(floats(&a[3]["obs"]).len(), 6, "{}", a[3]);
        assert!(floats(&a[3]["state"]).iter().all(|x| x.is_finite()));
        // An action past i64 is named as given, not saturated.
        let (b, _) =
            drive(EnvId::AcrobotV1, b"{\"cmd\":\"reset\"}\n{\"cmd\":\"step\",\"action\":18446744073709551615}\n");
        assert!(error_of(&b[1]).contains("action 18446744073709551615 is out of range"), "{}", b[1]);
    }

    #[test]
    fn reset_to_state_and_step_round_trip_exactly() {
        let input = b"{\"cmd\":\"reset\",\"state\":[0.1,-0.2,1.5,-3.25]}\n{\"cmd\":\"step\",\"action\":2}\n";
        let (a, stats) = drive(EnvId::AcrobotV1, input);
        assert_eq!(floats(&a[0]["state"]), [0.1, -0.2, 1.5, -3.25]);
        let mut env = Acrobot::new();
        let mut obs = [0.0f32; 6];
        env.reset_to(&[0.1, -0.2, 1.5, -3.25], &mut obs).unwrap();
        let out = env.step(2, &mut obs).unwrap();
        assert_eq!(floats(&a[1]["state"]), env.state());
        let want: Vec<f64> = obs.iter().map(|&x| f64::from(x)).collect();
        assert_eq!(floats(&a[1]["obs"]), want);
        assert_eq!(a[1]["reward"].as_f64(), Some(out.reward));
        assert_eq!(a[1]["terminated"], Value::Bool(false));
        assert_eq!(a[1]["truncated"], Value::Bool(false));
        assert_eq!(stats, DriverStats { requests: 2, errors: 0, resets: 1, steps: 1 });
    }

    #[test]
    fn mountain_car_state_and_terminal_reward() {
        let input = b"{\"cmd\":\"reset\",\"state\":[0.49,0.05]}\n{\"cmd\":\"step\",\"action\":2}\n{\"cmd\":\"step\",\"action\":2}\n";
        let (a, _) = drive(EnvId::MountainCarV0, input);
        assert_eq!(floats(&a[0]["obs"]), [f64::from(0.49f32), f64::from(0.05f32)]);
        assert_eq!(a[1]["terminated"], Value::Bool(true));
        assert_eq!(a[1]["reward"].as_f64(), Some(-1.0));
        assert!(error_of(&a[2]).contains("episode has ended"));
        let mut env = MountainCar::new();
        let mut obs = [0.0f32; 2];
        env.reset_to(&[0.49, 0.05], &mut obs).unwrap();
        env.step(2, &mut obs).unwrap();
        assert_eq!(floats(&a[1]["state"]), env.state());
    }

    #[test]
    fn acrobot_terminal_step_then_episode_over() {
        let pi = std::f64::consts::PI;
        let input = format!(
            "{{\"cmd\":\"reset\",\"state\":[{pi},0.0,0.0,0.0]}}\n{{\"cmd\":\"step\",\"action\":1}}\n{{\"cmd\":\"step\",\"action\":1}}\n"
        );
        let (a, stats) = drive(EnvId::AcrobotV1, input.as_bytes());
        assert_eq!(a[1]["terminated"], Value::Bool(true));
        assert_eq!(a[1]["reward"].as_f64(), Some(0.0));
        assert!(error_of(&a[2]).contains("episode has ended"));
        assert_eq!(stats.errors, 1);
    }

    #[test]
    fn truncation_then_episode_over() {
        let mut input = String::from("{\"cmd\":\"reset\",\"state\":[-0.5,0.0]}\n");
        for _ in 0..201 {
            input.push_str("{\"cmd\":\"step\",\"action\":1}\n");
        }
        let (a, stats) = drive(EnvId::MountainCarV0, input.as_bytes());
        assert_eq!(a[199]["truncated"], Value::Bool(false));
        assert_eq!(a[200]["truncated"], Value::Bool(true));
        assert!(error_of(&a[201]).contains("episode has ended"));
        assert_eq!(stats.steps, 200);
    }

    #[test]
    fn bad_requests_get_errors_and_the_session_goes_on() {
        let cases: &[(&[u8], &str)] = &[
            (br#"{"cmd":"step","action":0}"#, "step before reset"),
            (br#"{"cmd":"#, "malformed JSON"),
            (br#"not json"#, "malformed JSON"),
            (br#"{"cmd":"reset"} x"#, "malformed JSON"),
            (br#"[1,2]"#, "expected a JSON object"),
            (br#"{}"#, "missing \"cmd\""),
            (br#"{"cmd":"jump"}"#, "unknown command \"jump\""),
            (br#"{"cmd":3}"#, "unknown command 3"),
            (br#"{"cmd":"reset","sead":1}"#, "unknown field \"sead\""),
            (br#"{"cmd":"step","action":0,"action":2}"#, "field \"action\" is given twice"),
            (br#"{"cmd":"reset","cmd":"step","action":1}"#, "field \"cmd\" is given twice"),
            (br#"{"cmd":"reset","seed":-1}"#, "non-negative integer"),
            (br#"{"cmd":"reset","seed":1.5}"#, "non-negative integer"),
            (br#"{"cmd":"reset","seed":1,"state":[0,0,0,0]}"#, "not both"),
            (br#"{"cmd":"reset","state":[0,0,0]}"#, "needs 4 values"),
            (br#"{"cmd":"reset","state":[0,0,0,0,0]}"#, "needs 4 values"),
            (br#"{"cmd":"reset","state":[0,0,"x",0]}"#, "only numbers"),
            (br#"{"cmd":"reset","state":[0,0,null,0]}"#, "only numbers"),
            (br#"{"cmd":"reset","state":5}"#, "array of numbers"),
            (br#"{"cmd":"reset","state":[0,0,1e400,0]}"#, "malformed JSON"),
            (br#"{"cmd":"reset","state":[0,NaN,0,0]}"#, "malformed JSON"),
            (b"\xff\xfe", "not valid UTF-8"),
            // A valid reset, then bad steps.
            (br#"{"cmd":"reset","state":[0,0,0,0]}"#, ""),
            (br#"{"cmd":"step"}"#, "missing \"action\""),
            (br#"{"cmd":"step","action":-1}"#, "non-negative integer"),
            (br#"{"cmd":"step","action":1.5}"#, "non-negative integer"),
            (br#"{"cmd":"step","action":"1"}"#, "non-negative integer"),
            (br#"{"cmd":"step","action":3}"#, "out of range"),
            (br#"{"cmd":"step","action":18446744073709551615}"#, "out of range"),
            (br#"{"cmd":"step","action":1e30}"#, "non-negative integer"),
            (br#"{"cmd":"step","action":1,"x":0}"#, "unknown field \"x\""),
            // The environment is untouched by the errors above.
            (br#"{"cmd":"step","action":1}"#, ""),
        ];
        let mut input = Vec::new();
        for (line, _) in cases {
            input.extend_from_slice(line);
            input.push(b'\n');
        }
        let mut out = Vec::new();
        let stats = run(EnvId::AcrobotV1, &input[..], &mut out).unwrap();
        let answers: Vec<&[u8]> = out.split(|&b| b == b'\n').filter(|l| !l.is_empty()).collect();
        assert_eq!(answers.len(), cases.len());
        for ((line, want), got) in cases.iter().zip(&answers) {
            let got: Value = serde_json::from_slice(got).unwrap();
            if want.is_empty() {
                assert!(got.get("error").is_none(), "{got}");
            } else {
                let msg = error_of(&got);
                assert!(msg.contains(want), "input {:?}: expected {want:?} in {msg:?}", String::from_utf8_lossy(line));
            }
        }
        let last: Value = serde_json::from_slice(answers[answers.len() - 1]).unwrap();
        let mut env = Acrobot::new();
        let mut obs = [0.0f32; 6];
        env.reset_to(&[0.0; 4], &mut obs).unwrap();
        env.step(1, &mut obs).unwrap();
        assert_eq!(floats(&last["state"]), env.state());
        assert_eq!(stats.requests, cases.len() as u64);
        assert_eq!(stats.errors, cases.len() as u64 - 2);
        assert_eq!(stats.resets, 1);
        assert_eq!(stats.steps, 1);
    }

    #[test]
    fn blank_lines_crlf_and_missing_final_newline() {
        let input = b"\n   \n\r\n{\"cmd\":\"reset\",\"seed\":3}\r\n\n\t\n{\"cmd\":\"step\",\"action\":0}";
        let (a, stats) = drive(EnvId::AcrobotV1, input);
        assert_eq!(a.len(), 2);
        assert!(a[0].get("state").is_some());
        assert!(a[1].get("reward").is_some());
        assert_eq!(stats.requests, 2);
        let (a, stats) = drive(EnvId::AcrobotV1, b"");
        assert!(a.is_empty());
        assert_eq!(stats, DriverStats::default());
    }

    #[test]
    fn each_answer_is_flushed() {
        /// A writer that records how many bytes were written at each flush.
        struct Flushes {
            buf: Vec<u8>,
            at_flush: Vec<usize>,
        }
        impl Write for Flushes {
            fn write(&mut self, b: &[u8]) -> io::Result<usize> {
                self.buf.extend_from_slice(b);
                Ok(b.len())
            }
            fn flush(&mut self) -> io::Result<()> {
                self.at_flush.push(self.buf.len());
                Ok(())
            }
        }
        let mut w = Flushes { buf: Vec::new(), at_flush: Vec::new() };
        run(EnvId::AcrobotV1, &b"{\"cmd\":\"reset\"}\nx\n"[..], &mut w).unwrap();
        let ends: Vec<usize> = w.buf.iter().enumerate().filter(|&(_, &b)| b == b'\n').map(|(i, _)| i + 1).collect();
        assert_eq!(w.at_flush, ends);
    }

    #[test]
    fn an_absurd_state_is_refused_not_answered_with_null() {
        // A finite but absurd start state would overflow to non-finite values.
        let input = b"{\"cmd\":\"reset\",\"state\":[0,0,1e200,1e200]}\n{\"cmd\":\"step\",\"action\":1}\n";
        let (a, _) = drive(EnvId::AcrobotV1, input);
        assert!(error_of(&a[0]).contains("beyond what an f32 holds"), "{}", a[0]);
        assert!(error_of(&a[1]).contains("reset first"), "{}", a[1]);
    }

    /// Reset Acrobot to the state written as `text`: the bits of the answer's
    /// state and of `text` as read by Rust's correctly rounded `str::parse`.
    fn reset_bits(text: &[String]) -> (Vec<u64>, Vec<u64>) {
        let input = format!("{{\"cmd\":\"reset\",\"state\":[{}]}}", text.join(","));
        let (a, _) = drive(EnvId::AcrobotV1, input.as_bytes());
        let got = floats(&a[0]["state"]).iter().map(|x| x.to_bits()).collect();
        let want = text.iter().map(|t| t.parse::<f64>().unwrap().to_bits());
        (got, want.collect())
    }

    #[test]
    fn reset_takes_a_17_digit_state_bit_exactly() {
        // serde_json without `float_roundtrip` reads each of these one ulp off.
        let text = ["0.72071733755353673", "-3.7201590543197467", "2.1706926710639110", "-2.4149087489052006"];
        let (got, want) = reset_bits(&text.map(String::from));
        assert_eq!(got, want);
    }

    #[test]
    fn reset_takes_any_finite_state_exactly() {
        use rand::Rng as _;
        let mut rng = seeded(99);
        for i in 0..1_000 {
            let any = std::iter::repeat_with(|| f64::from_bits(rng.random())).find(|x| x.is_finite()).unwrap();
            let state = [
                rng.random_range(-10.0..10.0),
                any,
                rng.random::<f64>() * 1e-300,
                -rng.random::<f64>() * 1e-310, // subnormal
            ];
            let text = state.map(|x| match i % 3 {
                0 => format!("{x}"),
                1 => format!("{x:e}"),
                _ => format!("{x:.25e}"),
            });
            let (got, want) = reset_bits(&text);
            assert_eq!(got, want, "{text:?}");
        }
    }

    #[test]
    fn hostile_json_is_an_error_not_a_crash() {
        let input = format!("{}\n{{\"cmd\":\"reset\"}}\n", "[".repeat(100_000));
        let (a, stats) = drive(EnvId::AcrobotV1, input.as_bytes());
        assert!(error_of(&a[0]).contains("malformed JSON"), "{}", a[0]);
        assert!(a[1].get("state").is_some());
        assert_eq!((stats.requests, stats.errors), (2, 1));
    }
}
