"""Sensing: navigation errors, camera, disk detector, load UKF."""
