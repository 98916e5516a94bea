"""The scene file (`SCENE.toml`): what `authoring render` draws, through which cameras, into what.

Paths are relative to the scene file. Colours are sRGB values from 0 to 1 (what a colour picker
shows); the renderer converts them to linear light. Every key is checked: an unknown key, a wrong
type or an out-of-range value is an error naming the file, the section and the key.

    schema_version = 1

    [output]                          # required: a stimulus is made for a rig's refresh rate
    fps = 50                          # required: stereo pairs per second, 50 or "30000/1001"; a rig
                                      # plays it when its refresh_hz is a whole multiple (50 Hz:
                                      # rigs/offscreen-50hz.toml); animations are sampled at it
    frames = 200                      # default: the longest animation; a scene of poses only needs it
    eye_size = [768, 288]             # default: the cameras' image size (a uniform scale of it)
    display_aspect = "4/3"            # one eye's width/height as shown (default: square pixels)
    codec = "mjpeg"                   # mjpeg | ffv1 | h264
    msaa = 4                          # anti-aliasing samples per pixel: 1, 2 or 4
    background_rgb = [0.1, 0.1, 0.1]  # behind everything, or:
    # background_stimulus = "grasp-recording"  # a recorded stereo movie, frame k behind frame k:
    #                                 # a catalog id (in background_catalog, default the render's
    #                                 # --catalog), a manifest, or a movie file (background_layout)
    # background_catalog = "stimuli"
    # background_layout = "row-interleaved"    # for a movie file without a manifest (+ background_left_rows)

    [cameras]                         # two calibrated cameras (CAMERA.json as `authoring calibrate` writes)
    left = "left.cam.json"
    right = "right.cam.json"
    near_m = 0.01                     # clip distances (defaults 0.01 and 100)
    far_m = 100.0
    # or a display geometry: off-axis frusta through the screen, parallel axes (never toe-in).
    # World frame: origin at the screen centre, x right, y up, z towards the viewer, metres.
    # [cameras.display]
    # interocular_m = 0.063
    # screen_size_m = [0.52, 0.195]   # the screen area one eye's picture fills
    # distance_m = 0.57               # from the eyes to the screen plane
    # head_m = [0.0, 0.0, 0.0]        # the eyes' midpoint, from (0, 0, distance_m)

    [light]                           # optional: one directional light and an ambient term
    direction = [-0.4, -0.6, -1.0]    # towards the light (default: from above left, behind the camera)
    frame = "camera"                  # camera: the left camera's axes (x right, y down, z forward); world
    intensity = 1.0
    ambient = 0.35

    [[actor]]                         # one per model in the scene
    name = "hand"                     # optional, unique (default: the model's name)
    model = "hand-right"              # a built-in model, or a .glb/.gltf/.wrl (DOF table beside it) or .dofs.toml
    animation = "grasp.anim.json"     # `authoring animate` JSON; or pose = "ball.pose.json" (POSE.json)
    material = { base_rgb = [0.85, 0.7, 0.6], roughness = 0.6 }   # default: the mesh colours
    skinning = "linear"               # skinned meshes: linear | dual-quaternion (keeps twisting joints' volume)
    [actor.node_materials]            # optional: a material per node (names or glob patterns)
    "r_index*" = { base_rgb = [0.9, 0.2, 0.2] }

    [variant]                         # optional flat table, copied into the stimulus' provenance
    speed = 0.5

Materials: base_rgb, roughness (0..1, default 0.6), metallic (0..1, default 0), shading ("lit" or
"unlit": the base colour as it is, for markers and tests), texture (an image file multiplied with
base_rgb; meshes without texture coordinates are textured by triplanar projection in their node's
frame, one repeat per texture_scale_m, default 0.05 m). Without base_rgb a mesh keeps its own look:
a glTF prop's base colour factor, vertex colours and base colour texture (no material: light grey;
the factor and vertex colours are linear light and the texture sRGB-encoded, as glTF says, so a prop
looks as in Blender); base_rgb (sRGB-encoded) replaces all of them. A DOF table may have no DOFs: a rigid prop, placed by its pose's root.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from authoring.errors import RenderError
from authoring.export.encode import CODECS, Codec
from authoring.model.library import BUILTIN_MODELS
from authoring.model.skin import SKINNING_METHODS, SkinningMethod
from protocol.errors import ErrorCode, ValidationError
from protocol.schema import (
    Check,
    Choice,
    FilePath,
    Float,
    Int,
    MapOf,
    Maybe,
    Nested,
    Ratio,
    Record,
    Scalar,
    Text,
    TupleOf,
    Version,
    load_toml,
    read_record,
    refuse,
)
from protocol.stimulus import LAYOUTS, ROW_PARITIES, LayoutKind, RowParity

__all__ = [
    "SCHEMA_VERSION",
    "ActorSpec",
    "CameraFiles",
    "DisplayGeometry",
    "LightSpec",
    "MaterialSpec",
    "OutputSpec",
    "SceneFile",
    "load_scene",
    "read_material",
    "scene_from_toml",
]

SCHEMA_VERSION = 1
KIND = "scene"
MSAA_SAMPLES = (1, 2, 4)
MAX_ACTORS = 64
MAX_SCENE_BYTES = 1_000_000
Shading = Literal["lit", "unlit"]
SHADINGS: tuple[Shading, ...] = ("lit", "unlit")
LightFrame = Literal["camera", "world"]
LIGHT_FRAMES: tuple[LightFrame, ...] = ("camera", "world")


def _one_of(options: tuple[str, ...]) -> Choice:
    return Choice(options, quoted=False)


def _vector(size: int, lo: float, hi: float, rule: str) -> TupleOf:
    return TupleOf(Float(lo, hi), size, min_items=size, rule=rule)


def _optional(spec: Any) -> Maybe:
    return Maybe(spec, says_null=False)


RGB = _vector(3, 0.0, 1.0, "[red, green, blue], each from 0 to 1")
UNIT = Float(0.0, 1.0)
MSAA = Check(Int(1, 4), lambda samples: samples in MSAA_SAMPLES, "1, 2 or 4 samples per pixel")
FPS = Ratio(Fraction(1), Fraction(1000), rule="a frame rate from 1 to 1000, e.g. 50 or '30000/1001'")
ASPECT = Ratio(Fraction(1, 10), Fraction(10), rule="a width/height from 1/10 to 10, e.g. '4/3'")
EYE_SIZE = TupleOf(Int(8, 8192), 2, min_items=2, rule="[width, height], each from 8 to 8192 pixels")
NAME = Text(1, 128)
CAMERA_FILE = FilePath("a path to a CAMERA.json, relative to the scene file")
BACKGROUND = Check(Text(1, 4096), lambda text: bool(text.strip()), "a catalog id, a manifest or a movie file")


class _Table(Record):
    __slots__ = ()
    ALLOWED: ClassVar[str] = "a table"


@dataclass(frozen=True, slots=True, kw_only=True)
class MaterialSpec(_Table):
    """A surface: None for base_rgb means "the mesh's own colour"."""

    base_rgb: Annotated[tuple[float, float, float] | None, _optional(RGB)] = None
    roughness: Annotated[float, UNIT] = 0.6
    metallic: Annotated[float, UNIT] = 0.0
    shading: Annotated[Shading, _one_of(SHADINGS)] = "lit"  # unlit: the base colour as it is
    texture: Annotated[Path | None, _optional(FilePath("a path to an image, relative to the scene file"))] = None
    texture_scale_m: Annotated[float, Float(0.0, 100.0, lo_open=True)] = 0.05  # one triplanar repeat


@dataclass(frozen=True, slots=True, kw_only=True)
class ActorSpec(_Table):
    """One [[actor]]: a model with an animation or a pose, and its materials."""

    ALLOWED: ClassVar[str] = "an [[actor]] table (a model with an animation or a pose)"
    name: Annotated[str, NAME]  # unique in the scene; a file leaving it out gets the model's name
    model: Annotated[str, Text(1, 4096, rule="a built-in model name or a model file")]  # built-in, or a resolved path
    animation: Annotated[
        Path | None, _optional(FilePath("a path to an animation (ANIM.json), relative to the scene file"))
    ] = None
    pose: Annotated[Path | None, _optional(FilePath("a path to a pose (POSE.json), relative to the scene file"))] = None
    material: Annotated[MaterialSpec, Nested(MaterialSpec)] = field(default_factory=MaterialSpec)
    # (name or glob pattern, material), in file order
    node_materials: Annotated[tuple[tuple[str, MaterialSpec], ...],
                              MapOf(Text(1, 256), Nested(MaterialSpec), 1024, pairs=True)] = ()  # fmt: skip
    skinning: Annotated[SkinningMethod, _one_of(SKINNING_METHODS)] = "linear"


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraFiles:
    left: Path
    right: Path


@dataclass(frozen=True, slots=True, kw_only=True)
class DisplayGeometry(_Table):
    """Two eyes in front of a screen (world: origin at the screen centre, x right, y up, z to the viewer)."""

    interocular_m: Annotated[
        float, Float(0.0, 1.0, rule="the distance between the eyes in metres, from 0 to 1 (e.g. 0.063)")
    ]
    screen_size_m: Annotated[
        tuple[float, float],
        _vector(
            2, 0.001, 100.0, "[width, height] of the screen area one eye's picture fills, in metres (0.001 to 100)"
        ),
    ]
    distance_m: Annotated[
        float, Float(0.01, 1000.0, rule="the distance from the eyes to the screen plane in metres, from 0.01 to 1000")
    ]
    head_m: Annotated[
        tuple[float, float, float], _vector(3, -100.0, 100.0, "[x, y, z], 3 numbers from -100 to 100")
    ] = (0.0, 0.0, 0.0)


_EITHER_CAMERAS = "either left and right (CAMERA.json files) or a [cameras.display] table"


@dataclass(frozen=True, slots=True, kw_only=True)
class _Cameras(_Table):
    """[cameras]: two CAMERA.json files, or a display geometry; the clip distances."""

    ALLOWED: ClassVar[str] = "a table with left and right (CAMERA.json files) or [cameras.display]"
    left: Annotated[Path | None, _optional(CAMERA_FILE)] = None
    right: Annotated[Path | None, _optional(CAMERA_FILE)] = None
    display: Annotated[DisplayGeometry | None, _optional(Nested(DisplayGeometry))] = None
    near_m: Annotated[float, Float(0.0, 10.0, lo_open=True)] = 0.01
    far_m: Annotated[float, Float(0.0, 1e6, lo_open=True)] = 100.0

    def check(self) -> None:
        files = self.left is not None or self.right is not None
        if files == (self.display is not None):
            raise _rule("", ErrorCode.OUT_OF_RANGE, _EITHER_CAMERAS)
        for eye in ("left", "right"):
            if files and getattr(self, eye) is None:
                raise _rule(eye, ErrorCode.MISSING_FIELD, CAMERA_FILE.describe())
        if not self.near_m < self.far_m:
            raise _rule("near_m", ErrorCode.OUT_OF_RANGE, f"a distance less than far_m = {self.far_m:g}")


@dataclass(frozen=True, slots=True, kw_only=True)
class LightSpec(_Table):
    direction: Annotated[
        tuple[float, float, float], _vector(3, -1e3, 1e3, "[x, y, z], 3 numbers from -1000 to 1000")
    ] = (-0.4, -0.6, -1.0)
    frame: Annotated[LightFrame, _one_of(LIGHT_FRAMES)] = "camera"
    intensity: Annotated[float, Float(0.0, 100.0)] = 1.0
    ambient: Annotated[float, Float(0.0, 10.0)] = 0.35


@dataclass(frozen=True, slots=True, kw_only=True)
class OutputSpec(_Table):
    ALLOWED: ClassVar[str] = "an [output] table with fps = ... (stereo pairs per second)"
    fps: Annotated[Fraction, FPS]  # no default: the scene says the rate its stimulus is made for
    frames: Annotated[int | None, _optional(Int(1, 1_000_000))] = None  # default: the longest animation
    eye_size: Annotated[tuple[int, int] | None, _optional(EYE_SIZE)] = None  # default: the cameras' image size
    display_aspect: Annotated[Fraction | None, _optional(ASPECT)] = None  # default: square pixels
    codec: Annotated[Codec, _one_of(CODECS)] = "mjpeg"
    msaa: Annotated[int, MSAA] = 4
    background_rgb: Annotated[tuple[float, float, float], RGB] = (0.1, 0.1, 0.1)
    background_stimulus: Annotated[str | None, _optional(BACKGROUND)] = None  # a catalog id or a resolved path
    background_catalog: Annotated[
        Path | None, _optional(FilePath("a path to a catalog folder, relative to the scene file"))
    ] = None
    background_layout: Annotated[LayoutKind | None, _optional(_one_of(LAYOUTS))] = None
    background_left_rows: Annotated[RowParity, _one_of(ROW_PARITIES)] = "even"


@dataclass(frozen=True, slots=True, kw_only=True)
class _SceneKeys(Record):
    """The scene file's top level, key by key (`scene_from_toml` turns it into a `SceneFile`)."""

    schema_version: Annotated[
        int, Version(SCHEMA_VERSION, f"{SCHEMA_VERSION} (the version this reader understands)")
    ] = SCHEMA_VERSION
    output: Annotated[OutputSpec, Nested(OutputSpec)]
    cameras: Annotated[_Cameras, Nested(_Cameras)]
    light: Annotated[LightSpec, Nested(LightSpec)] = field(default_factory=LightSpec)
    actor: Annotated[tuple[ActorSpec, ...], TupleOf(Nested(ActorSpec), MAX_ACTORS, min_items=1)]
    variant: Annotated[dict[str, str | int | float | bool],
                       MapOf(Text(1, 64), Scalar(rule="a string, a number or a boolean (the variant table is flat)"), 256)] = field(default_factory=dict)  # fmt: skip

    def check(self) -> None:
        for index, actor in enumerate(self.actor):  # a file's actor moves (code may pose one itself)
            if (actor.animation is None) == (actor.pose is None):
                raise _rule(
                    f"actor[{index}]",
                    ErrorCode.OUT_OF_RANGE,
                    "exactly one of animation (ANIM.json) or pose (POSE.json)",
                )
        names = [actor.name for actor in self.actor]
        for index, name in enumerate(names):
            if names.index(name) != index:
                raise _rule(f"actor[{index}].name", ErrorCode.OUT_OF_RANGE,
                            f"a unique actor name (actor #{names.index(name) + 1} has it): set name = ...")  # fmt: skip


def _rule(field_path: str, code: ErrorCode, allowed: str) -> ValidationError:
    return ValidationError(f"field '{field_path}': expected {allowed}", code=code, field=field_path, allowed=allowed)


@dataclass(frozen=True, slots=True, kw_only=True)
class SceneFile:
    """A parsed, checked scene file; `path` is where it was read from (provenance, messages)."""

    path: Path
    output: OutputSpec
    actors: tuple[ActorSpec, ...]
    cameras: CameraFiles | None = None
    display: DisplayGeometry | None = None
    near_m: float = 0.01
    far_m: float = 100.0
    light: LightSpec = field(default_factory=LightSpec)
    variant: Mapping[str, str | int | float | bool] = field(default_factory=dict)


def _material_beside(material: MaterialSpec, base: Path) -> MaterialSpec:
    return material if material.texture is None else replace(material, texture=base / material.texture)


def read_material(data: Mapping[str, Any], base: Path, *, kind: str, path: Path | str, at: str) -> MaterialSpec:
    """A material table as a scene writes one (a batch spec's materials too), textures relative to
    `base`; refusals are `RenderError`s naming the file (`kind`, `path`), the section (`at`) and the key."""
    return _material_beside(read_record(MaterialSpec, data, kind=kind, path=path, error=RenderError, at=at), base)


def _with_names(data: Mapping[str, Any]) -> dict[str, Any]:
    """The data with each [[actor]] that names none named after its model (the file's default)."""
    actors = data.get("actor")
    if not isinstance(actors, list):
        return dict(data)
    named = [{"name": Path(raw["model"]).name.split(".")[0], **raw}
             if isinstance(raw, Mapping) and "name" not in raw and isinstance(raw.get("model"), str) else raw
             for raw in actors]  # fmt: skip
    return {**data, "actor": named}


def _check_presence(data: Mapping[str, Any], path: Path) -> None:
    """The keys that need, or exclude, one another, checked before the tables they hold are read."""
    cameras = data.get("cameras")
    if isinstance(cameras, Mapping) and ("left" in cameras or "right" in cameras) == ("display" in cameras):
        raise refuse(data, "cameras", ErrorCode.OUT_OF_RANGE, _EITHER_CAMERAS, kind=KIND, path=path, error=RenderError)
    output = data.get("output")
    if not isinstance(output, Mapping) or "background_stimulus" in output:
        if isinstance(output, Mapping) and "background_rgb" in output:
            raise refuse(data, "output.background_rgb", ErrorCode.OUT_OF_RANGE,
                         "no background_rgb beside background_stimulus: choose one background",
                         kind=KIND, path=path, error=RenderError)  # fmt: skip
        return
    for key in ("background_catalog", "background_layout", "background_left_rows"):
        if key in output:
            raise refuse(data, f"output.{key}", ErrorCode.OUT_OF_RANGE, f"no {key} without background_stimulus",
                         kind=KIND, path=path, error=RenderError)  # fmt: skip


def _actor_beside(actor: ActorSpec, base: Path) -> ActorSpec:
    return replace(
        actor,
        model=actor.model if actor.model in BUILTIN_MODELS else str(base / actor.model),
        animation=None if actor.animation is None else base / actor.animation,
        pose=None if actor.pose is None else base / actor.pose,
        material=_material_beside(actor.material, base),
        node_materials=tuple((pattern, _material_beside(m, base)) for pattern, m in actor.node_materials),
    )


def _output_beside(output: OutputSpec, base: Path) -> OutputSpec:
    stimulus, catalog = output.background_stimulus, output.background_catalog
    if stimulus is not None and catalog is None and (base / stimulus).exists():
        stimulus = str(base / stimulus)
    return replace(output, background_stimulus=stimulus, background_catalog=None if catalog is None else base / catalog)


def scene_from_toml(data: Mapping[str, Any], path: Path) -> SceneFile:
    """A checked `SceneFile` from parsed TOML read from `path` (relative paths are taken from its folder)."""
    base = path.parent
    _check_presence(data, path)
    keys = read_record(_SceneKeys, _with_names(data), kind=KIND, path=path, error=RenderError)
    cameras = keys.cameras
    files = (
        None
        if cameras.left is None or cameras.right is None
        else CameraFiles(left=base / cameras.left, right=base / cameras.right)
    )
    return SceneFile(
        path=path,
        output=_output_beside(keys.output, base),
        actors=tuple(_actor_beside(actor, base) for actor in keys.actor),
        cameras=files,
        display=cameras.display,
        near_m=cameras.near_m,
        far_m=cameras.far_m,
        light=keys.light,
        variant=keys.variant,
    )


def load_scene(path: str | Path) -> SceneFile:
    """Read and check a scene file."""
    path = Path(path)
    return scene_from_toml(load_toml(path, KIND, error=RenderError, max_bytes=MAX_SCENE_BYTES), path)
