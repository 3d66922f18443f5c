"""python3 -m lmm_train.torchrun ...: PyTorch's own torchrun (torch.distributed.run), with one bug
of Debian 12's python3-torch (1.13) on Python 3.11 worked around, and nothing else changed.

There, Std.from_str("0") (the default of --redirects and --tee) returns None, since Python 3.11
no longer lists a flag enum's zero member when iterating it, and every launch fails with
"AttributeError: 'NoneType' object has no attribute 'get'" before starting a worker. With a
PyTorch that parses it, this runs torchrun as it is; plain `torchrun` works the same there."""
from __future__ import annotations

import re
import sys


def _patch() -> None:
    from torch.distributed.elastic.multiprocessing import api
    if api.Std.from_str("0") is not None:
        return  # a PyTorch without the bug

    def from_str(cls, vm: str):
        if re.fullmatch(r"[0-3]", vm):
            return cls(int(vm))
        if re.fullmatch(r"(\d:[0-3],)*\d:[0-3]", vm):
            return {int(i): cls(int(v)) for i, v in (m.split(":") for m in vm.split(","))}
        raise ValueError(f"{vm} does not match a value in 0-3 or a mapping such as 0:1,1:2")
    api.Std.from_str = classmethod(from_str)


def main() -> int:
    _patch()
    from torch.distributed import run
    from torch.distributed.elastic.multiprocessing.errors import ChildFailedError
    sys.argv[0] = "torchrun"
    try:
        run.main()
    except ChildFailedError as e:  # its table of the failed ranks, without the launcher's own traceback
        print(f"torchrun: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
