"""The run loop of one Python actor, following ``protocol/README.md``
("How an actor takes part") step by step.

1. Join the run's space (prefix ``rl_RUN_``, root ``<tmp>/rl-iceoryx2-RUN/``)
   as node ``actor-I``.
2. Open ``rl/RUN/spec`` (retrying, bounded), read and validate the spec;
   make the K Gymnasium envs and the network.
3. Open the rest: ``transitions/I`` (slice publisher of ``batch``
   transitions) and the ``rl/RUN/transitions`` event, ``episodes``,
   ``weights``, ``credit/I`` (and its event), ``control``.
4. Wait for the first weights that pass the checks.
5. Before each step: credit-based flow control, blocking on the ``credit/I``
   event (never spinning).
6. Act, step, batch transitions with numpy into the loaned slice; publish
   and notify per full batch; report finished episodes.
7. Between steps take newer weights (by ``sequence``), stop on ``Control``
   STOP (publishing what is batched first).

Per-step Python work is one forward pass (or a row of pre-drawn uniform
actions with ``--random``), one policy draw, K env steps and one check of
their K results as a block (:meth:`envs.EnvSet.step`); transitions are
written as rows of a numpy structured array (``transition_dtype(obs_dim)``), never as
ctypes objects. The weights, control and credit subscribers are read every
step: an empty ``receive()`` costs about 0.2 µs, and reading credit every
step is what makes a new learner's smaller allowance count at once. The
command line makes numpy's BLAS single-threaded (:func:`cli.one_blas_thread`).
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import logging
import os
import shutil
import time
from dataclasses import dataclass, field

import numpy as np

from . import envs as envs_mod
from .messages import (
    COMMAND_STOP,
    EVERY_ACTOR,
    Control,
    Credit,
    EpisodeResult,
    TransitionWord,
    WeightsHeader,
    stride_words,
    transition_dtype,
)
from .network import Mlp
from .policy import Uniform, epsilon_greedy, softmax
from .recording import Recording
from .spec import POLICY_EPSILON_GREEDY, RawRunSpec, RunSpec, SpecError

log = logging.getLogger("rl_actor")

SPEC_WAIT_S = 30.0
FIRST_WEIGHTS_WAIT_S = 60.0
CREDIT_WAIT_S = 0.1
POLL_S = 0.02
# A run with no learner alive (nor the bridge standing for one) for this long
# while the actor waits for credit: its learner was killed without a STOP.
# Long enough for a launcher to restart a failed learner.
LEARNER_WAIT_S = 60.0
LOOK_EVERY_S = 1.0
LEARNER_NODES = ("learner", "bridge-away")


class ActorError(RuntimeError):
    """Anything that stops the actor, with a message for the user."""


@dataclass
class Options:
    run: str
    index: int
    envs: int | None = None
    seed: int | None = None
    gym_modules: list[str] = field(default_factory=list)
    random: bool = False
    learner_timeout: float = LEARNER_WAIT_S
    #: Also write every published transition to ``record/actor-<index>.tdat`` (:mod:`rl_actor.recording`).
    record: str | None = None


@dataclass
class Report:
    env_steps: int = 0
    episodes: int = 0
    weight_updates: int = 0
    weights_refused: int = 0
    credit_waits: int = 0
    seconds: float = 0.0

    def line(self, index: int) -> str:
        rate = self.env_steps / self.seconds if self.seconds > 0 else 0.0
        return (
            f"actor {index}: {self.env_steps} env steps, {self.episodes} episodes, "
            f"{self.weight_updates} weight versions taken, {self.weights_refused} refused, "
            f"{self.credit_waits} waits for credit, {rate:.0f} env steps/s"
        )


def run_root(run: str) -> str:
    """``<tmp>/rl-iceoryx2-RUN/`` with ``<tmp>`` as Rust's ``std::env::temp_dir()``."""
    tmp = os.environ.get("TMPDIR") or "/tmp"
    return os.path.join(tmp, f"rl-iceoryx2-{run}") + "/"


def check_run_id(run: str) -> None:
    ok = 1 <= len(run) <= 32 and all(c in "abcdefghijklmnopqrstuvwxyz0123456789-_" for c in run)
    if not ok:
        raise ActorError(f"run id {run!r}: 1-32 characters of a-z 0-9 - _")


class Actor:
    """One actor index of a run: its node, ports, envs, network and counters."""

    def __init__(self, opts: Options):
        import iceoryx2 as iox2

        self.iox2 = iox2
        self.opts = opts
        self.index = opts.index
        check_run_id(opts.run)
        run = opts.run
        self.prefix = f"rl/{run}/"
        cfg = iox2.config.default()
        cfg.global_cfg.prefix = iox2.FileName.new(f"rl_{run}_")
        cfg.global_cfg.root_path = iox2.Path.new(run_root(run))
        self.cfg = cfg
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(f"actor-{opts.index}"))
            .config(cfg)
            .create(iox2.ServiceType.Ipc)
        )
        self.report = Report()
        self.recording: Recording | None = None
        self.looked = time.monotonic()
        self.gone_since: float | None = None

    # --- step 2: the spec -------------------------------------------------
    def _service(self, name: str):
        return self.node.service_builder(self.iox2.ServiceName.new(self.prefix + name))

    def read_spec(self) -> RunSpec:
        iox2 = self.iox2
        deadline = time.monotonic() + SPEC_WAIT_S
        last = None
        service = None
        while service is None:
            try:
                service = self._service("spec").publish_subscribe(RawRunSpec).open()
            except iox2.PublishSubscribeOpenError as e:
                last = e
                if time.monotonic() > deadline:
                    raise ActorError(
                        f"no run spec from the learner of run {self.opts.run!r} within {SPEC_WAIT_S:.0f} s ({last}); "
                        f"is `learner --run {self.opts.run}` running?"
                    ) from None
                time.sleep(POLL_S)
        self._spec_service = service
        sub = service.subscriber_builder().create()
        while True:
            sample = sub.receive()
            if sample is not None:
                raw = RawRunSpec.from_buffer_copy(sample.payload().contents)
                sample.delete()
                break
            if time.monotonic() > deadline:
                raise ActorError(f"run {self.opts.run}: the spec service exists but no spec arrived in {SPEC_WAIT_S:.0f} s")
            time.sleep(POLL_S)
        sub.delete()
        try:
            spec = RunSpec.decode(raw)
        except SpecError as e:
            raise ActorError(f"run {self.opts.run}: {e}") from None
        if self.index >= spec.actors:
            raise ActorError(f"--index {self.index}, but the run has actors 0..{spec.actors}")
        if self.opts.envs is not None and self.opts.envs != spec.envs_per_actor:
            raise ActorError(
                f"--envs {self.opts.envs} differs from the run spec's {spec.envs_per_actor} environments per actor "
                f"(the learner's --envs)"
            )
        self.check_index_free()
        return spec

    # --- step 3: the other services -----------------------------------------
    def open_services(self, spec: RunSpec) -> None:
        iox2 = self.iox2
        i = self.index
        self.transitions = (
            self._service(f"transitions/{i}")
            .publish_subscribe(iox2.Slice[TransitionWord])
            .open()
            .publisher_builder()
            .initial_max_slice_len(spec.batch * stride_words(spec.obs_dim))
            .create()
        )
        self.transitions_event = self._service("transitions").event().open().notifier_builder().create()
        self.episodes = self._service("episodes").publish_subscribe(EpisodeResult).open().publisher_builder().create()
        self.weights_sub = (
            self._service("weights")
            .publish_subscribe(iox2.Slice[ctypes.c_float])
            .user_header(WeightsHeader)
            .open()
            .subscriber_builder()
            .create()
        )
        self.credit_sub = self._service(f"credit/{i}").publish_subscribe(Credit).open().subscriber_builder().create()
        self.credit_listener = self._service(f"credit/{i}").event().open().listener_builder().create()
        self.control_sub = self._service("control").publish_subscribe(Control).open().subscriber_builder().create()

    # --- weights ----------------------------------------------------------------
    def take_weights(self, spec: RunSpec, mlp: Mlp) -> bool:
        """Drain the weights subscriber; load the newest sound weights newer
        than ours. Refused ones are counted and logged, never used."""
        newest = None
        while True:
            sample = self.weights_sub.receive()
            if sample is None:
                break
            h = WeightsHeader.from_buffer_copy(sample.user_header().contents)
            fault, params = self._check_weights(spec, h, sample)
            if fault is not None:
                self.report.weights_refused += 1
                log.warning("actor %d: refused weights (sequence %d): %s", self.index, h.sequence, fault)
            elif params is not None and (newest is None or h.sequence > newest[0].sequence):
                newest = (h, params)
            sample.delete()
        if newest is None:
            return False
        self.header, params = newest
        mlp.load(params)
        self.report.weight_updates += 1
        return True

    def _check_weights(self, spec: RunSpec, h: WeightsHeader, sample) -> tuple[str | None, np.ndarray | None]:
        """``(None, a copy of the parameters)`` for sound weights, else ``(the fault, None)``."""
        if self.header is not None and h.sequence <= self.header.sequence:
            return None, None  # not newer: nothing to check or copy
        fault = self._header_fault(spec, h, sample)
        if fault is not None:
            return fault, None
        n = spec.n_params
        params = np.ctypeslib.as_array((ctypes.c_float * n).from_address(sample.payload_ptr)).copy()
        if not np.isfinite(params).all():
            return "a non-finite parameter", None
        return None, params

    def _header_fault(self, spec: RunSpec, h: WeightsHeader, sample) -> str | None:
        if h.algo != spec.algo:
            return f"algorithm code {h.algo}, the run's is {spec.algo}"
        if h.layout_hash != spec.layout_hash:
            return f"layout hash {h.layout_hash:#x}, the run's is {spec.layout_hash:#x}"
        n = int(sample.header.number_of_elements)
        if h.n_params != spec.n_params or n != spec.n_params:
            return f"{h.n_params} parameters in the header and {n} in the payload, the run has {spec.n_params}"
        if not (np.isfinite(h.epsilon) and np.isfinite(h.tau)):
            return f"non-finite epsilon {h.epsilon} or tau {h.tau}"
        if spec.policy != POLICY_EPSILON_GREEDY and not h.tau > 0:
            return f"softmax temperature {h.tau} is not positive"
        return None

    # --- control and credit -------------------------------------------------
    def stop_requested(self) -> bool:
        stop = False
        while True:
            sample = self.control_sub.receive()
            if sample is None:
                return stop
            c = sample.payload().contents
            if c.command == COMMAND_STOP and c.actor in (self.index, EVERY_ACTOR):
                stop = True
            sample.delete()

    def take_credit(self) -> None:
        while True:
            sample = self.credit_sub.receive()
            if sample is None:
                return
            c = Credit.from_buffer_copy(sample.payload().contents)
            sample.delete()
            if self.credit is None or c.consumed < self.credit.consumed:
                if self.credit is not None:
                    log.info("actor %d: a new learner took over; counting credit afresh", self.index)
                self.consumed0 = c.consumed
                self.published = 0
            self.credit = c

    def wait_event(self, seconds: float) -> None:
        # Blocks until the learner notifies (grant, weights, stop) or the time is up.
        self.credit_listener.timed_wait(self.iox2.Duration.from_secs_f64(seconds))

    # --- publishing ----------------------------------------------------------
    def flush(self) -> None:
        n = self.n_batched
        if n == 0:
            return
        # loan_slice_uninit counts elements (words); the bytes are copied whole, padding included.
        itemsize = self.batch.dtype.itemsize
        sample = self.transitions.loan_slice_uninit(n * itemsize // 8)
        view = np.ctypeslib.as_array((ctypes.c_uint8 * (n * itemsize)).from_address(sample.payload_ptr))
        view[:] = self.batch[:n].view(np.uint8)
        if self.recording is not None:
            # Recorded first, as the Rust actors do: what is published was recorded.
            self.recording.append(view)
        sample.assume_init().send()
        self.transitions_event.notify()
        self.published += n
        self.n_batched = 0

    def publish_episode(self, ret: float, length: int, env: int) -> None:
        self.episodes.send_copy(
            EpisodeResult(ret=ret, weights_version=self.header.version, length=length, actor=self.index, env=env)
        )

    def alive_node_names(self) -> list[str]:
        """The names of the run's nodes whose processes are alive, this actor's own included."""
        names = []
        for n in self.iox2.Node.list(self.iox2.ServiceType.Ipc, self.cfg):
            if isinstance(n, self.iox2.NodeState.Alive) and n._0.details is not None:
                names.append(n._0.details.name.as_str())
        return names

    def check_index_free(self) -> None:
        """Two actors of one index would interleave one stream's episodes."""
        if self.alive_node_names().count(f"actor-{self.index}") > 1:
            raise ActorError(f"run {self.opts.run} has another actor with --index {self.index} alive: each index is one actor")

    def check_learner(self) -> None:
        """While waiting for credit: give up once the run has had no learner alive for ``learner_timeout`` s."""
        now = time.monotonic()
        if now - self.looked < LOOK_EVERY_S:
            return
        self.looked = now
        if any(n in LEARNER_NODES for n in self.alive_node_names()):
            self.gone_since = None
        elif self.gone_since is None:
            self.gone_since = now
        elif now - self.gone_since >= self.opts.learner_timeout:
            raise ActorError(
                f"run '{self.opts.run}' has had no learner for {now - self.gone_since:.1f} s "
                "(it ended without telling the actors to stop): giving up"
            )

    def leave_unjoined(self) -> None:
        """No learner answered: drop this actor's node and remove the run's shared memory and files, which it
        made, unless another process of the run is alive (an actor still waiting, a learner starting late)."""
        iox2, cfg = self.iox2, self.cfg
        self.node = None
        gc.collect()
        if any(isinstance(n, iox2.NodeState.Alive) for n in iox2.Node.list(iox2.ServiceType.Ipc, cfg)):
            return
        prefix = f"rl_{self.opts.run}_"
        for name in os.listdir("/dev/shm"):
            if name.startswith(prefix):
                with contextlib.suppress(OSError):
                    os.remove(os.path.join("/dev/shm", name))
        shutil.rmtree(run_root(self.opts.run), ignore_errors=True)

    # --- the loop --------------------------------------------------------------
    def run(self) -> Report:
        try:
            spec = self.read_spec()
        except ActorError:
            self.leave_unjoined()
            raise
        k = spec.envs_per_actor
        seed = spec.seed if self.opts.seed is None else self.opts.seed
        gym_name = spec.env
        try:
            envs_mod.import_modules(self.opts.gym_modules)
            envset = envs_mod.EnvSet(gym_name, k, spec.obs_dim, spec.n_actions, seed, self.index)
        except envs_mod.EnvError as e:
            raise ActorError(str(e)) from None
        mlp = Mlp(spec.sizes, spec.bias, spec.activation)
        # The ε ladder: environment e acts with the broadcast ε to exponents[e].
        exponents = np.array(spec.epsilon_exponents(self.index), dtype=np.float32)
        eps_of, eps = None, np.zeros(k, dtype=np.float32)
        self.open_services(spec)
        log.info(
            "actor %d: run %s, env %s (Gymnasium %s) x%d, algo %s, batch %d",
            self.index, self.opts.run, spec.env, envs_mod.gym_id(spec.env), k, spec.algo_name, spec.batch,
        )
        self.header = None
        self.credit = None
        self.consumed0 = 0
        self.published = 0
        self.batch = np.zeros(spec.batch, dtype=transition_dtype(spec.obs_dim))
        # The fields that never change in a run are written once; _add writes the rest.
        self.batch["actor"] = self.index
        self.batch["obs_len"] = spec.obs_dim
        self.n_batched = 0
        self.recording = None
        if self.opts.record is not None:
            try:
                self.recording = Recording(
                    self.opts.record, self.index, spec.env, spec.obs_dim, spec.n_actions, spec.algo_name, seed
                )
            except OSError as e:
                raise ActorError(f"--record {self.opts.record}: cannot create the recording: {e}") from None
            log.info("actor %d: recording every transition to %s", self.index, self.recording.path)

        # Step 4: the first weights.
        deadline = time.monotonic() + FIRST_WEIGHTS_WAIT_S
        while not self.take_weights(spec, mlp):
            if self.stop_requested():
                return self.report
            if time.monotonic() > deadline:
                raise ActorError(f"run {self.opts.run}: no usable weights in {FIRST_WEIGHTS_WAIT_S:.0f} s")
            self.wait_event(POLL_S)
        log.info("actor %d: first weights received; stepping", self.index)

        rng = np.random.default_rng([seed & 0xFFFFFFFFFFFFFFFF, self.index, 0x5EED])
        next_obs = np.zeros((k, spec.obs_dim), dtype=np.float32)
        rewards = np.zeros(k, dtype=np.float32)
        flags = np.zeros(k, dtype=np.uint8)
        ep_ret = np.zeros(k, dtype=np.float64)
        ep_len = np.zeros(k, dtype=np.int64)
        env_index = np.arange(k, dtype=np.uint16)
        eps_greedy = spec.policy == POLICY_EPSILON_GREEDY
        n_actions = spec.n_actions
        uniform = Uniform(n_actions, k, rng) if self.opts.random else None
        batch = self.batch
        start = time.monotonic()
        while True:
            # Step 7: newer weights, STOP (an empty subscriber's receive() is about
            # 0.2 µs, so all three are polled every step, as the protocol says).
            self.take_weights(spec, mlp)
            if self.stop_requested():
                break
            # Step 5: credit.
            self.take_credit()
            c = self.credit
            if c is None or self.consumed0 + self.published + self.n_batched + k > c.allowance or (
                self.header.sequence < c.min_sequence
            ):
                self.flush()
                if self.stop_requested():
                    break
                self.report.credit_waits += 1
                self.check_learner()
                self.wait_event(CREDIT_WAIT_S)
                continue
            # Step 6: act.
            obs = envset.obs.copy()
            if uniform is not None:
                actions, probs = uniform()
            else:
                x = mlp.forward(obs)[:, :n_actions]
                if eps_greedy:
                    if self.header.epsilon != eps_of:
                        eps_of = self.header.epsilon
                        eps = np.power(np.float32(eps_of), exponents, dtype=np.float32)
                    actions, probs = epsilon_greedy(x, eps, rng)
                else:
                    actions, probs = softmax(x, self.header.tau, rng)
            try:
                ended = envset.step(actions, next_obs, rewards, flags)
            except envs_mod.EnvError as e:
                self.flush()
                raise ActorError(str(e)) from None
            self._add(obs, next_obs, rewards, probs, actions, flags, env_index, spec)
            self.report.env_steps += k
            ep_ret += rewards
            ep_len += 1
            for e in ended:
                self.publish_episode(float(ep_ret[e]), int(ep_len[e]), e)
                self.report.episodes += 1
                ep_ret[e] = 0.0
                ep_len[e] = 0
        self.flush()
        self.report.seconds = time.monotonic() - start
        if self.recording is not None:
            self.recording.close()
        envset.close()
        del batch
        return self.report

    def _add(self, obs, next_obs, rewards, probs, actions, flags, env_index, spec: RunSpec) -> None:
        """Append the K transitions of one step to the batch, publishing each full batch."""
        k = obs.shape[0]
        done = 0
        while done < k:
            start = self.n_batched
            take = min(k - done, spec.batch - start)
            rows = self.batch[start : start + take]
            src = slice(done, done + take)
            rows["weights_version"] = self.header.version
            rows["obs"] = obs[src]
            rows["next_obs"] = next_obs[src]
            rows["reward"] = rewards[src]
            rows["behaviour_prob"] = probs[src]
            rows["action"] = actions[src]
            rows["env"] = env_index[src]
            rows["flags"] = flags[src]
            self.n_batched += take
            done += take
            if self.n_batched == spec.batch:
                self.flush()


def run(opts: Options) -> Report:
    return Actor(opts).run()
