"""Built-in scenes by name; each lives in its own module."""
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
                                    Pancake1D, Pancake2DTilted, Pancake3D, KelvinHelmholtz2D, Hdm2D, Hdm2DSmall)}


def get_scene(name):
    """The scene class registered under `name`; KeyError lists the built-ins."""
    try:
        return SCENES[name]()
    except KeyError:
        raise KeyError(f"unknown scene {name!r}; built-in scenes: {', '.join(sorted(SCENES))}") from None
