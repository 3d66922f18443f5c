"""The trainer's main verbs (database, fit, export, evaluate, plot, bvh); grown by later issues."""


def add_verbs(sub) -> None:
    return None
