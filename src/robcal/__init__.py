"""robcal: kinematic calibration of serial industrial robots from distance measurements."""

__version__ = "0.1.0"
