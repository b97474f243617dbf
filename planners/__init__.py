"""Guidance planners: the variational integrator, the Euler baseline and (later) the DDP.

Imports point down only: planners may use slung_env's Task and Controller contracts; slung_env
never imports planners (controllers are found through entry points).
"""
