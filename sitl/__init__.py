"""The simulated boat: world stepping, PX4-like autopilot, conductivity emulator, MAVLink."""
