"""Runs on the boat: belief, strategies, vehicle and sensor ports, the mission loop.

Imports nothing from ``sitl``, ``vehicle_model`` or ``scenarios``: on the boat's computer
only MAVSDK and a serial port exist.
"""
