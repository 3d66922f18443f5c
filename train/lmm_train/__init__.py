"""lmm_train: the learned-motion-matching trainer (BVH -> database -> networks -> .lmm)."""
from .resources import version as _version

__version__ = _version()
