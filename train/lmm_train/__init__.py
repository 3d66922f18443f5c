"""lmm_train: the learned-motion-matching trainer (BVH -> database -> networks -> .lmm)."""
__version__ = "0.1.0"
