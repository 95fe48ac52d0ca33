"""The boat app: ``osl mission``, what runs on the boat's computer (and against ``osl sitl``).

It needs a field file (``autonomy.field``), MAVSDK and a serial port; it loads nothing of the
simulator (``tests/test_architecture.py`` and an end-to-end test check the modules of a running
mission).
"""
