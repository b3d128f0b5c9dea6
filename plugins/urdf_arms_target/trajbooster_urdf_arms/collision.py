"""Self-collision of the posed robot from the URDF's collision meshes (Pinocchio's geometry module, coal).

Why not MuJoCo: it does not read COLLADA (``.DAE``) meshes, which Baxter's URDF uses for collision; coal reads
them through assimp, and one check of Baxter's 41 collision bodies (547 pairs) costs ~0.2 ms.

Pairs checked: every pair of collision bodies, minus those an SRDF disables (``srdf`` of the arm, or the
``srdf/*.srdf`` files of an example-robot-data robot's folder), minus pairs on the same or adjacent links, minus
pairs already in contact at the start posture (meshes that overlap at rest, as MoveIt's setup assistant does
for "default" collisions). Arms that are one robot (same URDF and ``joint_prefix``) are checked together; two
separate robots (two Pandas) are each checked alone: contacts *between* them are not checked.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from trajbooster.core.robot_descriptions import share_dir
from trajbooster_urdf_arms.arm import ArmModel


def _srdfs(urdf: Path) -> list[Path]:
    for folder in (urdf.parent, urdf.parent.parent):
        found = sorted((folder / "srdf").glob("*.srdf"))
        if found:
            return found
    return []


class _Robot:
    """The geometry of one URDF robot and the arms (indices) that move it."""

    def __init__(self, urdf: Path, arms: list[ArmModel], arm_ids: list[int]):
        self.model = arms[0].model
        self.arm_ids = arm_ids
        self.geom = pin.buildGeomFromUrdf(self.model, str(urdf), pin.COLLISION, package_dirs=[str(share_dir().parent)])
        self.geom.addAllCollisionPairs()
        for srdf in _srdfs(urdf):
            pin.removeCollisionPairs(self.model, self.geom, str(srdf))
        self.q0 = arms[0].q0.copy()
        for a in arms[1:]:
            self.q0[a.iq] = a.q0[a.iq]
        self.data = self.model.createData()
        parents = self.model.parents
        objs = self.geom.geometryObjects
        keep = []
        for k, pair in enumerate(self.geom.collisionPairs):
            ja, jb = objs[pair.first].parentJoint, objs[pair.second].parentJoint
            if ja == jb or parents[ja] == jb or parents[jb] == ja:
                continue
            keep.append(k)
        self._keep_pairs(keep)
        touching = self._contacts(self.q0)
        self._keep_pairs([k for k in range(len(self.geom.collisionPairs)) if k not in set(touching)])

    def _keep_pairs(self, keep: list[int]) -> None:
        pairs = [self.geom.collisionPairs[k] for k in keep]
        self.geom.removeAllCollisionPairs()
        for p in pairs:
            self.geom.addCollisionPair(p)
        self.gdata = pin.GeometryData(self.geom)

    def _contacts(self, q: np.ndarray) -> list[int]:
        pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, False)
        return [k for k, r in enumerate(self.gdata.collisionResults) if r.isCollision()]

    def first_contact(self, q: np.ndarray) -> str | None:
        if not pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, True):
            return None
        objs = self.geom.geometryObjects
        for k, r in enumerate(self.gdata.collisionResults):
            if r.isCollision():
                p = self.geom.collisionPairs[k]
                return f"{objs[p.first].name} touches {objs[p.second].name}"
        return None


class SelfCollision:
    """Self-collision checks of a two-arm robot (see the module docstring).

    Args:
        arms: The two arms.
        urdfs: Their URDF files.
        prefixes: Their joint prefixes (arms with the same URDF and prefix are one robot).
    """

    def __init__(self, arms: tuple[ArmModel, ArmModel], urdfs: list[Path], prefixes: list[str]):
        self.arms = arms
        groups: dict[tuple[str, str], list[int]] = {}
        for i, (u, p) in enumerate(zip(urdfs, prefixes, strict=True)):
            groups.setdefault((str(u), p), []).append(i)
        self.robots = [_Robot(Path(u), [arms[i] for i in ids], ids) for (u, _), ids in groups.items()]

    @property
    def pairs(self) -> int:
        """Number of collision pairs checked."""
        return sum(len(r.geom.collisionPairs) for r in self.robots)

    def first_contact(self, q_arms: list[np.ndarray]) -> str | None:
        """The first touching pair (``"<body> touches <body>"``) with the arms at ``q_arms`` (moving joints of
        each arm), or None."""
        for robot in self.robots:
            q = robot.q0.copy()
            for i in robot.arm_ids:
                q[self.arms[i].iq] = q_arms[i]
            hit = robot.first_contact(q)
            if hit is not None:
                return hit
        return None
