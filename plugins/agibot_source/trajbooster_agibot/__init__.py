"""TrajBooster source plugin for Agibot-World: raw-layout reader, workspace mapper, bundled sample."""

from trajbooster_agibot.source import AgibotSource, sample_root

__all__ = ["AgibotSource", "sample_root"]
