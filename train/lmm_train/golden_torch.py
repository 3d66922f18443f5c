"""Golden vectors computed by PyTorch (filled in by the trainer issue)."""


def write_all(out) -> list:
    return []
