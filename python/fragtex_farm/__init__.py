"""fragtex-farm: render fragtex frames tile by tile on a Dask cluster.

``render(scene, output, ...)`` (see ``farm.render``) is the Python entry;
``fragtex-farm render`` the command (``cli``).
"""

from .farm import Report, render
from .tiles import FarmError

__version__ = "0.1.0"
__all__ = ["FarmError", "Report", "render", "__version__"]
