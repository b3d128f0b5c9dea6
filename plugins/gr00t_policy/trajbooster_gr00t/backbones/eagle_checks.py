"""What the ``eagle`` backbone needs, checked without torch (``trajbooster validate`` runs this)."""

from __future__ import annotations

import importlib.util

from trajbooster_gr00t.backbones.base import Backbone
from trajbooster_gr00t.backbones.configs import EAGLE_ASSETS_REPO, EagleBackboneConfig

PROCESSOR_FILES = ("config.json", "vocab.json", "merges.txt", "tokenizer_config.json", "processor_config.json",
                   "preprocessor_config.json")
PACKAGES = {"flash_attn": "flash-attn", "tree": "dm-tree"}
INSTALL_HINT = "pip install 'trajbooster-gr00t[eagle]' (flash-attn needs --no-build-isolation and CUDA)"


def missing_requirements(cfg: EagleBackboneConfig) -> list[tuple[str, str]]:
    """``(config field, what is missing)`` for every unmet requirement; empty when all are met."""
    problems = []
    wdir = cfg.weights_dir
    if not wdir.is_dir():
        problems.append(("weights_dir", f"GR00T N1.5 weights folder {wdir} does not exist; put a local copy of "
                                        "the checkpoint (config.json and *.safetensors) there (nothing is "
                                        "downloaded)"))
    else:
        if not (wdir / "config.json").is_file():
            problems.append(("weights_dir", f"{wdir / 'config.json'} is missing"))
        if not any(wdir.glob("*.safetensors")):
            problems.append(("weights_dir", f"no *.safetensors weights in {wdir}"))
    pdir = cfg.resolved_processor_dir
    absent = [f for f in PROCESSOR_FILES if not (pdir / f).is_file()]
    if absent:
        problems.append(("(processor assets)", f"Eagle processor folder {pdir} lacks {', '.join(absent)} (copy the "
                                          f"files of {EAGLE_ASSETS_REPO} there; nothing is downloaded)"))
    for module, dist in PACKAGES.items():
        if importlib.util.find_spec(module) is None:
            problems.append(("(packages)", f"package {dist!r} (module {module}) is not installed: {INSTALL_HINT}"))
    return problems


class EagleChecks(Backbone):
    """Class-level checks of the ``eagle`` backbone (its implementation subclasses this)."""

    @classmethod
    def check_config(cls, config: EagleBackboneConfig) -> list[tuple[str, str]]:
        """The unmet requirements (weights folder, processor files, packages)."""
        return missing_requirements(config)
