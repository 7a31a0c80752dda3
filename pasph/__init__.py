"""pasph: SPH and ASPH hydrodynamics.  `pasph.Simulation`, `pasph.load`, `pasph.register_scene` and
`pasph.Scene` are the Python API (pasph/api.py), imported on first use."""
__version__ = "0.1.0"

_API = ("Simulation", "load", "register_scene", "Scene")


def __getattr__(name):
    if name in _API:
        from . import api
        return getattr(api, name)
    raise AttributeError(f"module 'pasph' has no attribute {name!r}")
