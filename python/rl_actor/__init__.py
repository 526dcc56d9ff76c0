"""rl_actor: an actor in another language for the Rust learner.

It joins a run over iceoryx2 exactly as ``protocol/README.md`` describes
(the contract; nothing here relies on the Rust sources) and steps Gymnasium
environments. ``python -m rl_actor --help`` lists the commands.
"""

__version__ = "0.1.0"
