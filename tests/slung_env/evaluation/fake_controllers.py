"""A controller that breaks, for the runner's failure handling."""

import numpy as np

from slung_env.controllers import ReferenceFollower


class Broken(ReferenceFollower):
    """Follows the reference for five calls, then commands NaN."""

    name = "broken"

    def _act_impl(self, obs, info):
        if self.compute_time.count >= 5:
            return np.full(9, np.nan)
        return super()._act_impl(obs, info)


class Slow(ReferenceFollower):
    """The reference follower, `delay` seconds per call; at reset it leaves a file named by its
    process id in `pid_dir` (so a test can find, and kill, the worker flying it)."""

    name = "slow"

    def __init__(self, delay: float = 0.05, pid_dir: str | None = None) -> None:
        super().__init__()
        self.delay, self.pid_dir = float(delay), pid_dir

    def _reset_impl(self, task, obs, info):
        if self.pid_dir is not None:
            import os
            from pathlib import Path

            Path(self.pid_dir, str(os.getpid())).touch()

    def _act_impl(self, obs, info):
        import time

        time.sleep(self.delay)
        return super()._act_impl(obs, info)
