"""The slung-load world and benchmark: simulator, sensing, Gymnasium environment, evaluation.

Never imports `planners` or `agents`; controllers are found through the entry-point group
`slung_env.controllers` (see DESIGN.md).
"""
