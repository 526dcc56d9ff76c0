"""The command line: join a run, describe an env, or serve one as JSON lines.

- ``python -m rl_actor --run ID --index I [--envs K] [--seed S] [--gym-module M]... [--record DIR] [-v]``
- ``python -m rl_actor describe ENV [--gym-module M]...``
- ``python -m rl_actor serve ENV [--gym-module M]...``
- ``python -m rl_actor gym-speed ENV... [--seconds S] [--gym-module M]...``
  (not in the help: Gymnasium's own steps/s for ``launcher bench``, see
  :mod:`rl_actor.speed`)
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import logging
import os
import signal
import sys

INSTALL_HINT = "install the package with `pip install -e python/` (or `pip install iceoryx2 gymnasium numpy`)"


def _missing(e: ModuleNotFoundError) -> int:
    print(f"rl_actor: missing Python package {e.name!r}: {INSTALL_HINT}", file=sys.stderr)
    return 2


def _run_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m rl_actor",
        description="Join a run of the Rust learner as actor INDEX, stepping Gymnasium environments. "
        "Other commands: `describe ENV`, `serve ENV`.",
    )
    p.add_argument("--run", required=True, help="the run id the learner was started with")
    p.add_argument("--index", required=True, type=int, help="this actor's index in the run (0..actors)")
    p.add_argument("--envs", type=int, help="environments to step; must equal the learner's --envs")
    p.add_argument("--seed", type=int, help="seed of the environments and policy (default: the run's seed)")
    p.add_argument("--gym-module", action="append", default=[], metavar="M", help="import M first (repeatable)")
    p.add_argument(
        "--learner-timeout",
        type=float,
        metavar="SECONDS",
        help="once joined, give up after this long with no learner of the run alive (default 60); "
        "before, the run spec is waited for 30 s",
    )
    p.add_argument(
        "--record",
        metavar="DIR",
        help="also write every published transition to DIR/actor-INDEX.tdat (the Rust actors' format)",
    )
    p.add_argument("--random", action="store_true", help=argparse.SUPPRESS)  # uniform actions: a throughput probe
    p.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    return p


def _env_parser(cmd: str, what: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"python -m rl_actor {cmd}", description=what)
    p.add_argument("env", metavar="ENV", help="gym:<Id>, a Gymnasium id, or acrobot-v1 / mountaincar-v0")
    p.add_argument("--gym-module", action="append", default=[], metavar="M", help="import M first (repeatable)")
    return p


def _env_name(env: str) -> str:
    from .envs import BUILTIN

    return env if env.startswith("gym:") or env in BUILTIN else f"gym:{env}"


def _env_command(argv: list[str], name: str, help_text: str, action) -> int:
    """Parse ENV and --gym-module, import the user's modules, then `action(envs, env_name)`;
    a missing package or a bad environment is a clear message and exit code 2."""
    args = _env_parser(name, help_text).parse_args(argv)
    try:
        from . import envs
    except ModuleNotFoundError as e:
        return _missing(e)
    try:
        envs.import_modules(args.gym_module)
        return action(envs, _env_name(args.env))
    except ModuleNotFoundError as e:
        return _missing(e)
    except envs.EnvError as e:
        print(f"rl_actor {name}: {e}", file=sys.stderr)
        return 2


#: The signal on which an actor or a server prints every thread's Python stack to stderr: the launcher sends it
#: to an actor it is about to kill as hung (``--actor-timeout``), the learner to a server that did not answer in
#: time, so that the error says where it hung.
WHERE_SIGNAL = signal.SIGUSR1


def say_where_on_signal() -> None:
    """Print every thread's stack to stderr on :data:`WHERE_SIGNAL` (``faulthandler``: it works while the
    main thread is stuck in an env's C code or a sleep)."""
    faulthandler.register(WHERE_SIGNAL, all_threads=True)


def describe_main(argv: list[str]) -> int:
    def describe(envs, env: str) -> int:
        print(json.dumps(envs.describe(env)))
        return 0

    return _env_command(argv, "describe", "Print one JSON line describing a Gymnasium environment.", describe)


def serve_main(argv: list[str]) -> int:
    def serve_env(envs, env: str) -> int:
        from . import serve

        say_where_on_signal()
        serve.Server(env).serve()
        return 0

    return _env_command(argv, "serve", "Serve a Gymnasium environment as JSON lines on stdin/stdout.", serve_env)


#: The thread-count variables of the BLAS libraries numpy may be built with.
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")


def one_blas_thread() -> None:
    """Make numpy's BLAS single-threaded (unless the user set its variable), before numpy is imported.

    An actor's matrices are small (K rows): a threaded BLAS spends more on
    waking and syncing its threads than on the product. Measured on 2 busy
    cores, the 256×256 DQN forward pass of 16 observations: 850 µs with
    OpenBLAS's default threads, 74 µs with one.
    """
    for var in BLAS_THREADS:
        os.environ.setdefault(var, "1")


#: The longest ``gym-speed --seconds``.
MAX_GYM_SPEED_S = 600.0


def gym_speed_main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(
        prog="python -m rl_actor gym-speed",
        description="Print one JSON line per ENV: Gymnasium's own steps/s, one env, random actions.",
    )
    p.add_argument("env", metavar="ENV", nargs="+", help="gym:<Id>, a Gymnasium id, or acrobot-v1 / mountaincar-v0")
    p.add_argument("--seconds", type=float, default=2.0, help="how long to step each env (default 2)")
    p.add_argument("--gym-module", action="append", default=[], metavar="M", help="import M first (repeatable)")
    args = p.parse_args(argv)
    if not 0 < args.seconds <= MAX_GYM_SPEED_S:
        print(f"rl_actor gym-speed: --seconds {args.seconds}: must be in (0, {MAX_GYM_SPEED_S}]", file=sys.stderr)
        return 2
    try:
        from . import envs, speed
    except ModuleNotFoundError as e:
        return _missing(e)
    try:
        envs.import_modules(args.gym_module)
        for env in args.env:
            print(json.dumps(speed.gym_speed(_env_name(env), args.seconds)), flush=True)
    except ModuleNotFoundError as e:
        return _missing(e)
    except envs.EnvError as e:
        print(f"rl_actor gym-speed: {e}", file=sys.stderr)
        return 2
    return 0


def run_main(argv: list[str]) -> int:
    args = _run_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s")
    if args.index < 0 or args.index > 0xFFFE:
        print(f"rl_actor: --index {args.index} is out of range 0..65535", file=sys.stderr)
        return 2
    if args.seed is not None and not 0 <= args.seed < 2**64:
        print(f"rl_actor: --seed {args.seed}: from 0 to 2^64 - 1", file=sys.stderr)
        return 2
    if args.envs is not None and args.envs < 1:
        print(f"rl_actor: --envs {args.envs}: at least 1", file=sys.stderr)
        return 2
    if args.learner_timeout is not None and not (0 < args.learner_timeout < float("inf")):
        print(f"rl_actor: --learner-timeout {args.learner_timeout}: a positive number of seconds", file=sys.stderr)
        return 2
    one_blas_thread()
    say_where_on_signal()
    try:
        from . import actor
        import iceoryx2  # noqa: F401
        import gymnasium  # noqa: F401
    except ModuleNotFoundError as e:
        return _missing(e)
    opts = actor.Options(
        run=args.run,
        index=args.index,
        envs=args.envs,
        seed=args.seed,
        gym_modules=args.gym_module,
        random=args.random,
        record=args.record,
    )
    if args.learner_timeout is not None:
        opts.learner_timeout = args.learner_timeout
    try:
        report = actor.run(opts)
    except actor.ActorError as e:
        print(f"rl_actor: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"rl_actor: actor {args.index} interrupted", file=sys.stderr)
        return 130
    print(report.line(args.index), file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "describe":
        return describe_main(argv[1:])
    if argv and argv[0] == "serve":
        return serve_main(argv[1:])
    if argv and argv[0] == "gym-speed":
        return gym_speed_main(argv[1:])
    return run_main(argv)
