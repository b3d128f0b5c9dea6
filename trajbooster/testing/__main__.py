"""``python -m trajbooster.testing``: list the contract checks by kind, with the capability each needs."""

from __future__ import annotations

import sys

from trajbooster.testing.runner import ordered_catalogue


def main() -> int:
    """Write the catalogue as ``kind  [capability]  check  summary`` lines to stdout."""
    specs = ordered_catalogue()
    width = max(len(s.name) for s in specs)
    for spec in specs:
        doc = (spec.func.__doc__ or "").strip().splitlines()
        need = f"[{spec.requires}]" if spec.requires else ""
        sys.stdout.write(f"{spec.kind:<17} {need:<12} {spec.name:<{width}}  {doc[0] if doc else ''}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
