"""panav: privacy-aware robot navigation (the PANav method).

Pipeline, one sub-package per stage: :mod:`panav.ingest` (point clouds to a scene),
:mod:`panav.maps` (metric maps and the bundle), :mod:`panav.topology`,
:mod:`panav.planning`, :mod:`panav.selection`, :mod:`panav.evaluation`,
:mod:`panav.export`. Pictures: :mod:`panav.render`. Synthetic buildings:
:mod:`panav.synth`.
"""
from .errors import (DataFormatError, EmptyDataError, ExitStatus, InputError, MalformedRowsWarning, NoRouteError,
                     PanavError, PanavWarning, UnknownRoomError, VLMError)

__version__ = "0.1.0"

__all__ = ["DataFormatError", "EmptyDataError", "ExitStatus", "InputError", "MalformedRowsWarning", "NoRouteError",
           "PanavError", "PanavWarning", "UnknownRoomError", "VLMError", "__version__"]
