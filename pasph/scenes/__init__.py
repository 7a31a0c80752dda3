"""Built-in scenes by name; each lives in its own module."""
from .from_file import FromFile
from .gresho2d import Gresho2D
from .hdm2d import Hdm2D, Hdm2DSmall
from .kelvin_helmholtz2d import KelvinHelmholtz2D
from .noh2d import Noh2D
from .pancake1d import Pancake1D
from .pancake2d_tilted import Pancake2DTilted
from .pancake3d import Pancake3D
from .plane_wave1d import PlaneWave1D
from .plane_wave2d import PlaneWave2D
from .plane_wave3d import PlaneWave3D
from .rotational_flow2d import RotationalFlow2D
from .sedov2d import Sedov2D
from .sod1d import Sod1D
from .sod2d import Sod2D
from .vacuum1d import Vacuum1D
from .vacuum2d import Vacuum2D

SCENES = {cls.name: cls for cls in (Sod1D, Sod2D, Sedov2D, Noh2D, Gresho2D, PlaneWave1D, PlaneWave2D,
                                    PlaneWave3D, RotationalFlow2D, Vacuum1D, Vacuum2D,
                                    Pancake1D, Pancake2DTilted, Pancake3D, KelvinHelmholtz2D, Hdm2D, Hdm2DSmall,
                                    FromFile)}


def get_scene(name, values=None, dimension=None, box=None):
    """The scene registered under `name`, for the configuration `values` (a scene whose shape comes from its
    input, from_file, reads it there; a restart passes the snapshot's dimension and box); KeyError lists
    the built-ins."""
    try:
        cls = SCENES[name]
    except KeyError:
        raise KeyError(f"unknown scene {name!r}; built-in scenes: {', '.join(sorted(SCENES))}") from None
    if hasattr(cls, "for_values"):
        return cls.for_values(values or {}, dimension, box)
    return cls()
