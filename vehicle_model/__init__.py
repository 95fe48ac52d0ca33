"""Physics only: hull, thrusters, river current, filament plume.

Pure and deterministic: no I/O, no clock, no imports from the rest of osl-sitl.
Frames: local ENU metres (x east, y north), z positive *down* from the water surface
for depths. Randomness always comes from a numpy ``Generator`` passed in by the caller.
"""
