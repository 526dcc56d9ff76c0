"""An actor that no learner answers says so and leaves no shared memory or files of the run behind."""

import os
import unittest

from rl_actor import actor


class UnjoinedTest(unittest.TestCase):
    def test_no_learner_leaves_nothing(self):
        run = f"t{os.getpid()}-unjoined"
        waited = actor.SPEC_WAIT_S
        actor.SPEC_WAIT_S = 0.3
        try:
            with self.assertRaises(actor.ActorError) as caught:
                actor.run(actor.Options(run=run, index=0))
        finally:
            actor.SPEC_WAIT_S = waited
        self.assertIn(f"no run spec from the learner of run {run!r}", str(caught.exception))
        left = [n for n in os.listdir("/dev/shm") if n.startswith(f"rl_{run}_")]
        self.assertEqual(left, [])
        self.assertFalse(os.path.exists(actor.run_root(run)))


if __name__ == "__main__":
    unittest.main()
