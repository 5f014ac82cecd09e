"""panav: privacy-aware robot navigation (the PANav method).

Pipeline, one sub-package per stage: :mod:`panav.ingest` (point clouds to a scene),
:mod:`panav.maps` (metric maps and the bundle), :mod:`panav.topology`,
:mod:`panav.planning`, :mod:`panav.selection`, :mod:`panav.evaluation`,
:mod:`panav.export`. Pictures: :mod:`panav.render`. Synthetic buildings:
:mod:`panav.synth`.
"""
from .errors import (DataFormatError, EmptyDataError, ExitStatus, InputError, MalformedRowsWarning, NoRouteError,
                     PanavError, PanavWarning, UnknownRoomError, VLMError)

__version__ = "0.2.0"


def data_path(name: str):
    """Path of a file shipped in the package's ``data`` folder (e.g. ``"s3dis_topology/area_4.json"``)."""
    from importlib import resources

    return resources.files("panav") / "data" / name

__all__ = ["DataFormatError", "EmptyDataError", "ExitStatus", "InputError", "MalformedRowsWarning", "NoRouteError",
           "PanavError", "PanavWarning", "UnknownRoomError", "VLMError", "__version__", "data_path"]
