"""transboat-gym: learning and benchmarking control of the TransBoat, a transformable USV.

Importing the package registers the Gymnasium ids (``TransBoat/Tracking-v0``, ...) and nothing
more: no numba compilation, no environment built. It first brings numba's disk cache in line
with the kernels' sources (:mod:`.kernel_cache`: a kernel inlines callees of other files, which
numba's own cache key does not cover). The physics lives in :mod:`transboat_gym.dynamics`.
"""

from . import kernel_cache
from .envs.registration import ENV_IDS, register_envs

__version__ = "0.1.0"

kernel_cache.refresh()  # before any kernel module is imported (they are imported lazily)
register_envs()

__all__ = ["ENV_IDS", "__version__", "register_envs"]
