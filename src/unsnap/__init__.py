"""unsnap: affordance-guided, dual-arm teleoperated disassembly of snap-fit parts."""

from unsnap.errors import UnsnapError

__version__ = "0.1.0"
__all__ = ["UnsnapError", "__version__"]
