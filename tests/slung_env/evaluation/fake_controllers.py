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
