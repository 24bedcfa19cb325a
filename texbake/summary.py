"""What a job did, for people (the CLI's table) and scripts (`--json`): filled by the stages that do it."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass
class OutputInfo:
    """One file written."""

    path: str
    kind: str
    width: int
    height: int
    channels: int
    pixel_type: str
    colorspace: str | None


@dataclass
class MeshSummary:
    """What happened to one mesh."""

    name: str
    source: str
    faces: int
    vertices: int
    uv_method: str
    charts: int | None
    covered_texels: int
    coverage: float
    overlap_texels: int
    overlap_faces: int
    degenerate_uv_faces: int
    outside_uv_faces: int
    layout: dict[str, float] = field(default_factory=dict)
    """Layout quality (texbake.uv.metrics): stretch, distortion, density spread, folds."""
    outputs: list[OutputInfo] = field(default_factory=list)
    qa: list[dict[str, Any]] = field(default_factory=list)
    """Per map: `inside_geometry` and (transfer maps) `ray_miss` shares of the covered texels."""
    seconds: dict[str, float] = field(default_factory=dict)
    tiles: list[int] = field(default_factory=list)
    """The UDIM tiles baked, in a job that bakes tiles (each output names its tile)."""
    texture_sets: list[str] = field(default_factory=list)
    """The materials baked as texture sets of their own, in a mesh that bakes one per material."""


@dataclass
class JobSummary:
    """What a job did."""

    config: str
    config_hash: str
    version: str
    resolution: tuple[int, int]
    meshes: list[MeshSummary] = field(default_factory=list)
    environments: list[dict[str, Any]] = field(default_factory=list)
    """Per environment step and probe: its key, files, and SH9 coefficients or sun when made."""
    impostors: list[dict[str, Any]] = field(default_factory=list)
    """Per impostor: its key, files, frame grid and bounds."""
    warnings: list[str] = field(default_factory=list)
    cache: dict[str, Any] = field(default_factory=dict)
    """With a cache: its folder, and how many units were `baked`, `restored` (put back) or `current`."""
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data, with the QA section (`qa_section`) under `qa`."""
        data = asdict(self)
        data["qa"] = qa_section(data)
        return data


# The layout figures the QA section repeats per mesh.
_LAYOUT_QA = ("stretch_l2", "stretch_linf", "texel_density_spread", "utilization", "flipped_faces")


def qa_section(job: dict[str, Any]) -> dict[str, Any]:
    """A job's QA report from its summary data: per mesh the layout's overlap, stretch, texel-density spread
    and use of the square, and per map the shares of texels inside geometry, of transfer rays that met
    nothing and the count of values that were not finite; with the job's warnings."""
    meshes = []
    for m in job.get("meshes", []):
        covered = max(1, m["covered_texels"])
        layout = {k: m["layout"][k] for k in _LAYOUT_QA if k in m["layout"]}
        meshes.append(
            {
                "name": m["name"],
                "overlap_texels": m["overlap_texels"],
                "overlap_share": m["overlap_texels"] / covered,
                "overlap_faces": m["overlap_faces"],
                "outside_uv_faces": m["outside_uv_faces"],
                **layout,
                "maps": m["qa"],
            }
        )
    return {"config": job.get("config"), "meshes": meshes, "warnings": job.get("warnings", [])}
