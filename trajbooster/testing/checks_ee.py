"""Checks for :class:`~trajbooster.core.interfaces.EndEffectorMapper` components."""

from __future__ import annotations

import numpy as np

from trajbooster.core.types import JointTrajectory
from trajbooster.testing.base import check, ensure, ensure_close, fail
from trajbooster.testing.fixtures import closure_sweep

INVERSE_ATOL = 1e-3
"""Allowed closure error of ``inverse(map(c))``."""
MIN_CLOSING_TRAVEL = 1e-2
"""rad; closing a hand must move at least one joint this far."""
EXTRA_JOINT = "trajbooster_contract_extra_joint"


def ensure_joint_names(names, what: str = "joint_names") -> tuple[str, ...]:
    """Fail unless ``names`` is a non-empty tuple/list of unique non-empty strings; return it as a tuple."""
    ensure(isinstance(names, tuple | list) and len(names) > 0, f"{what} is {names!r}, expected non-empty names")
    bad = [n for n in names if not isinstance(n, str) or not n]
    ensure(not bad, f"{what} holds non-string or empty names: {bad[:3]!r}")
    dups = sorted({n for n in names if list(names).count(n) > 1})
    ensure(not dups, f"{what} are not unique: {dups[:3]!r} repeat")
    return tuple(names)


def _mapped(mapper, closure: np.ndarray) -> JointTrajectory:
    out = mapper.map(closure)
    ensure(isinstance(out, JointTrajectory), f"map returned {type(out).__name__}, expected JointTrajectory")
    return out


@check("ee_mapper")
def check_ee_joint_names(mapper) -> None:
    """``joint_names`` are unique, non-empty strings."""
    ensure_joint_names(mapper.joint_names)


@check("ee_mapper")
def check_ee_map_shape(mapper) -> None:
    """``map(closure_sweep())`` is a finite ``(T, J)`` JointTrajectory named ``joint_names`` in that order."""
    c = closure_sweep()
    out = _mapped(mapper, c)
    names = tuple(mapper.joint_names)
    ensure(tuple(out.names) == names, f"map names {list(out.names)} differ from joint_names {list(names)}")
    ensure(out.positions.shape == (c.shape[0], len(names)),
           f"map positions are {out.positions.shape}, expected {(c.shape[0], len(names))}")
    ensure(np.issubdtype(out.positions.dtype, np.floating) and np.all(np.isfinite(out.positions)),
           f"map positions must be finite floats (dtype {out.positions.dtype})")


@check("ee_mapper")
def check_ee_inverse_round_trip(mapper) -> None:
    """``inverse(map(c))`` recovers ``c`` for closures across ``[0, 1]``."""
    c = closure_sweep()
    back = np.asarray(mapper.inverse(_mapped(mapper, c)))
    ensure_close(back, c, "inverse(map(closure)) vs closure", atol=INVERSE_ATOL)


@check("ee_mapper")
def check_ee_inverse_by_name(mapper) -> None:
    """``inverse`` matches joints by name: extra joints and another column order give the same closure."""
    c = closure_sweep()
    out = _mapped(mapper, c)
    plain = np.asarray(mapper.inverse(out))
    rng = np.random.default_rng(0)
    names = (EXTRA_JOINT,) + tuple(reversed(out.names))
    cols = np.concatenate([rng.uniform(-1, 1, (c.shape[0], 1)), out.positions[:, ::-1]], axis=1)
    back = np.asarray(mapper.inverse(JointTrajectory(names, cols)))
    ensure_close(back, plain, "inverse of a shuffled superset of the joints vs of map's own columns",
                 atol=INVERSE_ATOL)


@check("ee_mapper")
def check_ee_bad_closure(mapper) -> None:
    """Closures outside ``[0, 1]``, NaN, or of the wrong shape raise ValueError."""
    good = closure_sweep(5)
    cases = {
        "closure 1.5": np.clip(good + 0.5, 0, 1.5),
        "closure -0.2": good - 0.2,
        "NaN closure": np.where(np.arange(5)[:, None] == 2, np.nan, good),
        "shape (T, 3)": np.concatenate([good, good[:, :1]], axis=1),
        "shape (T,)": good[:, 0],
    }
    for what, value in cases.items():
        try:
            mapper.map(value)
        except ValueError:
            continue
        except Exception as exc:
            fail(f"map({what}) raised {type(exc).__name__} ({exc}), expected ValueError")
        fail(f"map({what}) returned instead of raising ValueError")


@check("ee_mapper")
def check_ee_open_closed_differ(mapper) -> None:
    """Closing the hand (closure 0 -> 1) moves at least one joint by 0.01 rad."""
    out = _mapped(mapper, np.array([[0.0, 0.0], [1.0, 1.0]]))
    travel = float(np.max(np.abs(out.positions[1] - out.positions[0])))
    ensure(travel >= MIN_CLOSING_TRAVEL,
           f"open and closed hands differ by at most {travel:.3g} rad, expected >= {MIN_CLOSING_TRAVEL}")
