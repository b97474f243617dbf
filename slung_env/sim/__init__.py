"""The world simulator: vehicle, flight controller, cable, load, wind, stepper."""
