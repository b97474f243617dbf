"""The slung-load world and benchmark: simulator, sensing, Gymnasium environment, evaluation.

Never imports `planners` or `agents`; controllers are found through the entry-point group
`slung_env.controllers` (pyproject.toml; the README's Tour has the layering).
"""

from gymnasium.envs.registration import register

GUIDANCE_PERIOD = 0.1  # [s], Sec. 6.1

# each id's vector entry point is the native batch: gym.make_vec(id, num_envs=N,
# vectorization_mode="vector_entry_point", **kwargs) steps N envs in one compiled call
VECTOR_ENTRY_POINT = "slung_env.vector_env:SlungLoadVectorEnv"

register(  # maneuver= keyword
    id="SlungLoad-v0",
    entry_point="slung_env.env:make_time_limited",
    vector_entry_point=VECTOR_ENTRY_POINT,
)
for _name, _id in (
    ("hover", "SlungLoadHover-v0"),
    ("waypoint", "SlungLoadWaypoint-v0"),
    ("circle", "SlungLoadCircle-v0"),
    ("waypoint_smooth", "SlungLoadWaypointSmooth-v0"),
):
    # no max_episode_steps here: a fixed count cannot follow gym.make's guidance_period and
    # duration (it cut episodes short). The entry point wraps the env in a TimeLimit at the
    # maneuver's end for the arguments given (env.spec.max_episode_steps tells it), and the
    # native batch, given no count by gym.make_vec, truncates there by itself: see
    # slung_env.env.make_time_limited
    register(
        id=_id,
        entry_point="slung_env.env:make_time_limited",
        vector_entry_point=VECTOR_ENTRY_POINT,
        kwargs={"maneuver": _name},
    )
