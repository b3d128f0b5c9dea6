"""Configuration: one pydantic model per component, selected by ``type``, and the run file that ties them.

Component configs subclass :class:`ComponentConfig` and declare ``type: Literal["<name>"] = "<name>"``.
Fields holding a component of some kind use :func:`component` so that the ``type`` is looked up in the
registry *after* plugins have loaded; an unknown type lists the installed ones, and errors carry the
full path (``retarget.worker.kp``).

Why a registry lookup in a validator instead of a static ``Union``: the set of component classes is only
known once entry points are loaded, and plugins can nest components of their own kinds (a G1 retarget
model holds a worker and a manager). The validator builds the same discriminated choice at validation
time and keeps pydantic's error locations.
"""

from __future__ import annotations

import difflib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    ValidationInfo,
    model_validator,
)

from trajbooster.core import default_registry
from trajbooster.core.errors import ConfigError


class ComponentConfig(BaseModel):
    """Base of every component config: strict keys and a ``type`` discriminator."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    type: str


def _dispatch(kind: str):
    def validate(value: Any, info: ValidationInfo) -> Any:
        registry = (info.context or {}).get("registry")
        if registry is None:
            registry = default_registry.get()
        return registry.parse_config(kind, value)

    return validate


def component(kind: str) -> Any:
    """Annotated type for a field holding the config of a component of ``kind``.

    Example::

        class MyRetargetConfig(ComponentConfig):
            type: Literal["mine"] = "mine"
            worker: component("g1.worker") = Field(default_factory=lambda: {"type": "model_based"},
                                                   validate_default=True)
    """
    return Annotated[SerializeAsAny[ComponentConfig], BeforeValidator(_dispatch(kind)), ComponentKind(kind)]


@dataclass(frozen=True)
class ComponentKind:
    """Marker in a :func:`component` field's metadata: the kind its ``type`` is looked up in."""

    kind: str


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ExportConfig(_Strict):
    """How target episodes become a LeRobot dataset."""

    enabled: bool = Field(True, description="write the LeRobot dataset (off: retarget only)")
    format: Literal["v3", "v2.1"] = Field("v3", description=(
        "dataset layout of dataset/. v3: what LeRobot 0.4.4 reads and trains on. v2.1: one file per episode, "
        "meta/episodes.jsonl and tasks.jsonl, what Isaac-GR00T N1.5's loader reads; the v3 dataset the "
        "project's own policy trains on is kept in export/dataset_v3/"))
    repo_id: str = Field("trajbooster/retargeted", description="LeRobot repo id stored in the dataset metadata")
    cameras: dict[str, str] = Field(
        default_factory=lambda: {"head": "ego_view"},
        description="source camera name -> feature name suffix (observation.images.<suffix>)")
    gr00t_video_keys: dict[str, str] | None = Field(
        None, description=("further names modality.json gives a camera: GR00T video key -> feature suffix (each "
                           "camera is also listed under its suffix). None: the first camera is also rs_view, the "
                           "key GR00T's unitree_g1 data configs read"))
    image_size: tuple[int, int] | None = Field(
        (224, 224), description="(H, W) frames are resized to; None keeps the source size")
    use_videos: bool = Field(True, description="store camera frames as videos (off: PNG images inside the parquet files)")
    vcodec: str = Field("h264", description="video codec for LeRobot's encoder (h264, libsvtav1, ...)")
    robot_type: str | None = Field(
        None, description="LeRobot robot_type in info.json; None takes the retarget model's (unitree_g1 for the G1)")
    shard_size: int = Field(8, ge=1, description="episodes per atomically written shard")
    min_valid_fraction: float = Field(
        1.0, ge=0.0, le=1.0, description="episodes with fewer valid frames are not exported")
    observation_extras: dict[str, list[str]] = Field(
        default_factory=dict, description="episode extras written as further observation features: extras key -> "
        "channel names; each episode's extras[key] ((T, D) or (D,), the latter repeated over the episode, e.g. "
        "a task suite's object and goal positions) becomes observation.<key>. Empty by default")

    def video_aliases(self) -> dict[str, str]:
        """``gr00t_video_keys`` with its default resolved."""
        if self.gr00t_video_keys is not None:
            return dict(self.gr00t_video_keys)
        first = next(iter(self.cameras.values()), None)
        return {"rs_view": first} if first not in (None, "rs_view") else {}

    @model_validator(mode="after")
    def _video_keys_name_cameras(self) -> ExportConfig:
        suffixes = set(self.cameras.values())
        for key, suffix in self.video_aliases().items():
            if suffix not in suffixes:
                raise ValueError(f"gr00t_video_keys: {key!r} names camera {suffix!r}, which is not exported "
                                 f"(cameras give {sorted(suffixes)}); name one of those or drop the entry")
            if key in suffixes and key != suffix:
                raise ValueError(f"gr00t_video_keys: {key!r} is already the name of camera {key!r}")
        return self


class ClosedLoopConfig(_Strict):
    """Closed-loop evaluation of the trained policy in the ``task_suite`` (off while ``episodes_per_cell`` is 0)."""

    episodes_per_cell: int = Field(0, ge=0, description="episodes per task and bucket (0: no closed-loop "
                                                        "evaluation; 40 gives +-15 % intervals)")
    seed: int = Field(0, description="layout seed: the same seed gives every policy the same unseen layouts")
    video_per_task: int = Field(4, ge=0, description="episodes per task shown in the video grid")
    tasks: list[str] | None = Field(None, description="only these tasks (default: all of the suite's)")
    samples: int = Field(1, ge=1, description="execute the mean of this many sampled action chunks per query "
                         "(1: one sample, as GR00T deploys; more averages out an imprecise policy's spread)")


class TrainingConfig(_Strict):
    """Which policy stages to run."""

    ppt: bool = Field(True, description="post-pre-train on the exported triplets")
    post_train_dataset: Path | None = Field(None, description="LeRobot dataset of target-domain data")
    evaluate_dataset: Path | None = Field(
        None, description="dataset for offline evaluation (default: the post-training dataset)")
    eval_episodes: list[int] | None = Field(None, description="held-out episode indices for evaluation")
    closed_loop: ClosedLoopConfig = Field(default_factory=ClosedLoopConfig, description="closed-loop evaluation in the task suite")


class ExecutionConfig(_Strict):
    """Where and how retargeting runs."""

    backend: Literal["local", "ray"] = Field("local", description="local: in this process; ray: episodes spread over a pool of Ray workers")
    ray_address: str | None = Field(None, description="Ray cluster address; None starts a local runtime")
    ray_runtime_env: dict[str, Any] | None = Field(
        None, description="Ray runtime_env for the workers (env_vars, working_dir, pip, ...; see Ray's docs); "
                          "None: the workers use the environment Ray was started in")
    num_workers: int = Field(1, ge=1, description="Ray retarget workers (long-lived actors of one CPU each)")
    max_episodes: int | None = Field(None, ge=1, description="stop after this many source episodes")


class RunConfig(_Strict):
    """A whole run: one YAML file."""

    name: str = Field("run", description="run name shown in the summary and the report")
    output_dir: Path = Field(Path("runs/default"), description="run directory (relative to the working directory); re-running resumes it")
    seed: int = Field(0, description="run seed; each episode's seed is derived from it and the episode id")
    source: component("source") = Field(description="where the source episodes come from")
    workspace_mapper: component("workspace_mapper") = Field(description="maps source wrist poses into the target's workspace")
    ee_mapper: component("ee_mapper") = Field(description="maps gripper closure to the target's hand joints")
    retarget: component("retarget") = Field(description="drives the target robot along the mapped trajectories")
    export: ExportConfig = Field(default_factory=ExportConfig, description="the LeRobot dataset written")
    policy: component("policy") | None = Field(None, description="policy trained on the export (None: no training)")
    task_suite: component("task_suite") | None = Field(None, description="physics tasks for closed-loop "
                                                                         "evaluation (from the target plugin)")
    training: TrainingConfig = Field(default_factory=TrainingConfig, description="which policy stages run, on what")
    execution: ExecutionConfig = Field(default_factory=ExecutionConfig, description="where retargeting runs")


def _loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif "[" in str(part) or "function-" in str(part):
            continue  # pydantic's internal validator labels
        else:
            out += ("." if out else "") + str(part)
    return out or "(root)"


def format_validation_error(exc: ValidationError) -> list[tuple[str, str]]:
    """``(dotted path, message)`` pairs from a pydantic error."""
    problems = []
    for err in exc.errors():
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        problems.append((_loc(err["loc"]), msg))
    return problems


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping with the safe loader; errors name the file."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError([("(file)", "not found")], str(path)) from None
    except yaml.YAMLError as exc:
        raise ConfigError([("(file)", f"not valid YAML: {exc}")], str(path)) from None
    if not isinstance(data, dict):
        raise ConfigError([("(root)", "the file must hold a mapping")], str(path))
    return data


def parse_run_config(data: dict[str, Any], registry: Any = None, source: str | None = None,
                     base_dir: Path | None = None) -> RunConfig:
    """Validate a run mapping. Relative paths in it stay relative to the working directory.

    Raises:
        ConfigError: listing every problem with its full path.
    """
    ctx = {"registry": registry} if registry is not None else None
    try:
        return RunConfig.model_validate(data, context=ctx)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc), source) from None


def load_run_config(path: str | Path, registry: Any = None,
                    overrides: dict[str, Any] | None = None) -> RunConfig:
    """Load and validate a run YAML file, applying ``dotted.key: value`` overrides first."""
    data = load_yaml(path)
    for key, value in (overrides or {}).items():
        node = data
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError([(key, f"cannot override inside non-mapping {p!r}")], str(path))
        node[parts[-1]] = value
    try:
        return parse_run_config(data, registry, str(path))
    except ConfigError as exc:
        hints = {}
        for key in overrides or {}:
            found = suggest_key(key, data, registry)
            if found is not None:
                hints[found[0]] = f"unknown key (from --set {key}); {found[1]}"
        if not hints:
            raise
        problems = [(p, hints.pop(p) if p in hints and "Extra inputs" in m else m) for p, m in exc.problems]
        raise ConfigError(problems + list(hints.items()), exc.source) from None


def _field_model(field_info: Any, value: Any, registry: Any) -> type[BaseModel] | None:
    """The model class a field's value is validated by: a nested model, or the registered config class of
    a component field whose value names its ``type``."""
    metadata = list(field_info.metadata)  # an optional component (``component(k) | None``) keeps it in the union
    for arg in typing.get_args(field_info.annotation):
        metadata += getattr(arg, "__metadata__", ())
    for meta in metadata:
        if isinstance(meta, ComponentKind):
            if registry is None or not isinstance(value, dict) or "type" not in value:
                return None
            try:
                return registry.get(meta.kind, value["type"]).config_cls
            except Exception:  # an unknown type has its own error
                return None
    candidates = [field_info.annotation, *typing.get_args(field_info.annotation)]
    for ann in candidates:
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            return ann
    return None


def suggest_key(key: str, data: dict[str, Any], registry: Any = None) -> tuple[str, str] | None:
    """For a dotted override ``key`` that names a field no model has: ``(unknown prefix, "did you mean ...")``
    with the closest existing keys at that level (``difflib``); None when every part exists or nothing is close.

    ``data`` is the run mapping (overrides applied): it gives the ``type`` of component fields on the way.
    """
    model: type[BaseModel] | None = RunConfig
    node: Any = data
    parts = key.split(".")
    for i, part in enumerate(parts):
        if model is None:
            return None
        fields = model.model_fields
        if part not in fields:
            close = difflib.get_close_matches(part, list(fields), n=3, cutoff=0.6)
            if not close:
                return None
            prefix = ".".join(parts[:i])
            options = [".".join(filter(None, [prefix, c, *parts[i + 1:]])) for c in close]
            return ".".join(parts[: i + 1]), "did you mean " + " or ".join(options) + "?"
        node = node.get(part) if isinstance(node, dict) else None
        model = _field_model(fields[part], node, registry)
    return None


def dump_config(cfg: BaseModel) -> str:
    """YAML text of a (resolved) config, every default filled in."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)
