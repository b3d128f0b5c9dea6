"""Words and units for the summary's keys, and number formatting, so that no table shows a raw key."""

from __future__ import annotations

from typing import Any

# key -> (words, unit); the unit is appended to the formatted value ("" for counts and ratios)
WORDS: dict[str, tuple[str, str]] = {
    # episodes
    "selected": ("Episodes selected", ""),
    "ok": ("Retargeted and valid", ""),
    "invalid": ("Retargeted but invalid (a wrist off target or a fall)", ""),
    "skipped": ("Skipped (bad input, reason below)", ""),
    "failed": ("Failed (an error while processing)", ""),
    "exported": ("Exported to the LeRobot dataset", ""),
    "not_processed": ("Not processed yet (run again to continue)", ""),
    # tracking and throughput
    "pos_err_mean_cm": ("Mean wrist position error", "cm"),
    "rot_err_mean_deg": ("Mean wrist orientation error", "deg"),
    "valid_fraction_mean": ("Frames within tolerance", "%"),
    "frames": ("Frames retargeted", ""),
    "retarget_seconds": ("Simulation time spent retargeting", "s"),
    "frames_per_s": ("Retargeting speed", "frames/s"),
    "realtime_factor": ("Speed against real time", "x"),
    # workspace fit (values are per hand: left / right)
    "x_mean_m": ("Mean forward hand position x, left / right", "m"),
    "x_std_m": ("Spread (standard deviation) of x, left / right", "m"),
    "episodes": ("Episodes used", ""),
    "excluded_frames": ("Frames left out as outliers", ""),
    "max_one_episode_change_x_m": ("Largest change of the x statistics when one episode is left out", "m"),
    # training
    "steps": ("Optimiser steps run", ""),
    "total_steps": ("Steps in total (with earlier resumed runs)", ""),
    "final_loss": ("Final flow-matching loss (mean of the last logged steps)", ""),
    "seconds": ("Training time", "s"),
    "samples_per_s": ("Training speed", "samples/s"),
    "training_frames": ("Training frames", ""),
    "checkpoint": ("Checkpoint", ""),
    "cpu_seconds": ("CPU time", "s"),
    "threads": ("Torch threads", ""),
    "data_setup_seconds": ("Data set-up time", "s"),
    "cached_frames": ("Frames cached in memory", ""),
    "cache_mib": ("Frame cache size", "MiB"),
    # evaluation
    "dataset": ("Evaluated on", ""),
    "checkpoint_stage": ("Checkpoint evaluated (training stage)", ""),
    "num_episodes": ("Held-out episodes", ""),
    "num_steps": ("Action steps scored", ""),
    "eval_samples": ("Chunks sampled per frame (k)", ""),
    "scored_action_dims": ("Action channels scored (varying in training)", ""),
    "constant_action_dims": ("Action channels left out (constant in training)", ""),
    "bar_episodes": ("Training episodes the simple predictors look up", ""),
    "dtw": ("Open-loop joint trajectory distance after time alignment (DTW)", "rad"),
}
SUFFIX_UNITS = {"_cm": "cm", "_deg": "deg", "_m": "m", "_s": "s", "_seconds": "s", "_mib": "MiB", "_rad": "rad"}
PERCENT = {"valid_fraction_mean"}


def words(key: str) -> tuple[str, str]:
    """``(words, unit)`` of a summary key; unknown keys are spelled out from the key, with its unit suffix."""
    if key in WORDS:
        return WORDS[key]
    for suffix, unit in SUFFIX_UNITS.items():
        if key.endswith(suffix):
            return spell(key[: -len(suffix)]), unit
    return spell(key), ""


def spell(key: str) -> str:
    """A key in words: separators become spaces, the first letter upper case (``left_arm`` -> ``Left arm``)."""
    text = key.replace("/", ": ").replace("_", " ").replace(".", " ").strip()
    return text[:1].upper() + text[1:]


def fmt(value: Any, unit: str = "", percent: bool = False) -> str:
    """A value for a reader: 4 significant digits, whole numbers without decimals, lists joined by " / "."""
    if value is None:
        return "not computed"
    if isinstance(value, list | tuple):
        return " / ".join(fmt(v) for v in value) + (f" {unit}" if unit else "")
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if percent:
        return f"{100 * value:.1f} %"
    text = f"{value:.0f}" if float(value).is_integer() and abs(value) < 1e9 else f"{value:.4g}"
    return f"{text} {unit}" if unit else text


def rows(values: dict[str, Any], keys: list[str] | None = None) -> list[list[str]]:
    """``[words, value with unit]`` rows of ``values`` (only ``keys`` and in their order, when given)."""
    out = []
    for k in keys if keys is not None else list(values):
        if k not in values:
            continue
        label, unit = words(k)
        out.append([label, fmt(values[k], unit, percent=k in PERCENT)])
    return out
