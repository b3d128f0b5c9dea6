"""WorkspaceMapper ``identity``: pass-through for sources whose episodes are already in the target's frame.

A source may place its end effectors in ``target_workspace`` itself (the ``lerobot`` source does, through each
arm's ``base``); then there is nothing to map. This mapper checks that the episode is in that frame and holds
only finite poses and closures, and returns it unchanged with no frame flagged ``clipped``. It neither scales
nor clips: keeping the hands inside the target's reach is then the source configuration's job.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

from trajbooster.core.config import ComponentConfig
from trajbooster.core.errors import EpisodeError
from trajbooster.core.interfaces import WorkspaceMapper
from trajbooster.core.types import SourceEpisode


class IdentityMapperConfig(ComponentConfig):
    """Mapper ``identity`` (no settings): episodes must already be in ``target_workspace``."""

    type: Literal["identity"] = "identity"


class IdentityMapper(WorkspaceMapper):
    """Returns episodes already in :attr:`WorkspaceMapper.target_frame` unchanged (``clipped`` all False)."""

    capabilities: ClassVar[frozenset[str]] = frozenset({"identity"})

    def map(self, episode: SourceEpisode) -> SourceEpisode:
        """The episode itself, ``clipped`` set to all False.

        Raises:
            EpisodeError: the episode is in another frame, or holds non-finite poses or closures.
        """
        eid = episode.episode_id
        if episode.frame != self.target_frame:
            raise EpisodeError(f"identity maps nothing: the episode is in frame {episode.frame!r}, not "
                               f"{self.target_frame!r} (use a mapper for that frame, or have the source emit "
                               f"{self.target_frame!r})", episode=eid, field="frame")
        for name in ("ee_pos", "ee_quat", "closure"):
            arr = np.asarray(getattr(episode, name))
            if not np.isfinite(arr).all():
                frame = int(np.argwhere(~np.isfinite(arr))[0][0])
                raise EpisodeError(f"non-finite value at frame {frame}", episode=eid, field=name)
        meta = dict(episode.meta)
        meta["workspace_mapping"] = {"mapper": "identity", "clipped_frames": 0, "source_frame": episode.frame}
        return episode.replace(clipped=np.zeros(episode.num_frames, dtype=bool), meta=meta)

    def contract_episode(self) -> SourceEpisode:
        """The contract kit's input: a synthetic episode already in ``target_workspace``."""
        from trajbooster.testing.fixtures import synthetic_episode

        return synthetic_episode(0, num_frames=45, frame=self.target_frame, with_video=False)
