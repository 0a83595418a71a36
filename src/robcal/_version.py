"""robcal's version, in a module of its own: modules that write it into their outputs import it
from here, not from the package root (whose re-exports import nearly everything)."""

__version__ = "0.1.0"
