"""The render benchmark's baseline: the simplest stereo render loop that does the renderer's work.

The same prepared scene (`authoring.render.job.RenderJob`: the exported skinned hand and the ball,
the same cameras, poses and frames), drawn the way one would write it first:

- per pair, every vertex posed on the CPU (numpy linear blend of the frame's joint matrices, the
  same rows the renderer's vertex shader reads) and the positions and normals uploaded;
- per eye, one draw of everything with Lambert shading into a 4x multisampled framebuffer of the
  eye's size (over a full-eye quad of the background movie's frame, or a clear colour), a resolve
  (`glBlitFramebuffer`), a read-back;
- M-JPEG (two streams of one Matroska file, PyAV's own RGB -> YUV conversion) in a second thread;
- the background movie, when there is one, decoded in the drawing thread.

No linear light, no checksums, no manifest: what it leaves out is what the renderer adds on top.
"""

from __future__ import annotations

import queue
import threading
from pathlib import Path
from typing import Any

import av
import moderngl
import numpy as np
from numpy.typing import NDArray

from authoring.render.job import RenderJob

__all__ = ["render_minimal"]

_VERTEX = """
#version 330
in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;
uniform mat4 view_projection;
out vec3 v_normal;
out vec3 v_color;
void main() {
    v_normal = in_normal;
    v_color = in_color;
    gl_Position = view_projection * vec4(in_position, 1.0);
}
"""
_FRAGMENT = """
#version 330
in vec3 v_normal;
in vec3 v_color;
uniform vec3 light_direction;
uniform float ambient;
out vec4 color;
void main() {
    float lambert = max(dot(normalize(v_normal), light_direction), 0.0);
    color = vec4(v_color * (ambient + lambert), 1.0);
}
"""
_QUAD_VERTEX = """
#version 330
out vec2 uv;
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    uv = vec2(p.x, 1.0 - p.y);
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
"""
_QUAD_FRAGMENT = """
#version 330
in vec2 uv;
uniform sampler2D picture;
out vec4 color;
void main() { color = texture(picture, uv); }
"""
SAMPLES = 4


def _mesh(job: RenderJob) -> tuple[NDArray[np.float32], NDArray[np.int64], NDArray[np.float32], NDArray[np.uint32]]:
    """Every actor's vertices in one array: (V, 20) as the renderer stores them, their actor's index,
    a colour per vertex (its material's) and one index buffer."""
    vertices, owners, colours, indices = [], [], [], []
    offset = 0
    for k, actor in enumerate(job.actors):
        geometry = actor.geometry
        colour = np.zeros((len(geometry.vertices), 3), dtype=np.float32)
        for group in geometry.groups:
            used = geometry.indices[group.first_index : group.first_index + group.index_count]
            colour[used] = group.base_linear
        vertices.append(geometry.vertices)
        owners.append(np.full(len(geometry.vertices), k))
        colours.append(colour)
        indices.append(geometry.indices + offset)
        offset += len(geometry.vertices)
    return np.concatenate(vertices), np.concatenate(owners), np.concatenate(colours), np.concatenate(indices)


def _pose(
    vertices: NDArray[np.float32], owners: NDArray[np.int64], matrices: list[NDArray[np.float32]]
) -> NDArray[np.float32]:
    """(V, 6) world positions and normals: each vertex's four rows blended by its weights."""
    rows = np.concatenate(matrices)  # (R, 7, 4): texel j of a row is column j of its matrix
    first = np.cumsum([0] + [len(m) for m in matrices[:-1]])
    joints = vertices[:, 8:12].astype(np.int64) + first[owners][:, None]
    weights = vertices[:, 12:16]
    blended = np.einsum("vk,vkcr->vcr", weights, rows[joints, :4, :])  # (V, 4 columns, 4 rows)
    position = np.einsum("vcr,vc->vr", blended[:, :3, :3], vertices[:, 0:3]) + blended[:, 3, :3]
    normal = np.einsum("vcr,vc->vr", blended[:, :3, :3], vertices[:, 3:6])
    return np.ascontiguousarray(np.concatenate([position, normal], axis=1), dtype=np.float32)


def _encode(
    path: Path, eye_size: tuple[int, int], fps: Any, pairs: queue.Queue[Any], failed: list[BaseException]
) -> None:
    try:
        with av.open(str(path), "w", format="matroska") as container:
            streams = []
            for title in ("left", "right"):
                stream = container.add_stream("mjpeg", rate=fps)
                stream.width, stream.height, stream.pix_fmt = eye_size[0], eye_size[1], "yuvj420p"
                stream.metadata["title"] = title
                streams.append(stream)
            index = 0
            while (pair := pairs.get()) is not None:
                for stream, rgb in zip(streams, pair, strict=True):
                    frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
                    frame.pts = index
                    container.mux(stream.encode(frame))
                index += 1
            for stream in streams:
                container.mux(stream.encode(None))
    except BaseException as exc:  # noqa: BLE001 - handed to the drawing thread, which raises it
        failed.append(exc)
        while pairs.get() is not None:  # let the drawing thread finish
            pass


def _backgrounds(movie: Path, start: int, stop: int) -> Any:
    """(left, right) rgb24 frames start .. stop - 1 of a two-stream movie, decoded here."""
    with av.open(str(movie)) as left, av.open(str(movie)) as right:
        eyes = zip(left.decode(video=0), right.decode(video=1), strict=False)
        for index, (a, b) in enumerate(eyes):
            if index >= stop:
                return
            if index >= start:
                yield a.to_ndarray(format="rgb24"), b.to_ndarray(format="rgb24")


def render_minimal(job: RenderJob, start: int, stop: int, out: Path, background: Path | None = None) -> int:
    """Draw frames start .. stop - 1 of `job` the simple way into `out` (M-JPEG .mkv); the pairs drawn."""
    width, height = job.eye_size
    ctx = moderngl.create_standalone_context(backend="egl", require=330)  # type: ignore[arg-type]
    pairs: queue.Queue[Any] = queue.Queue(maxsize=6)
    failed: list[BaseException] = []
    encoder = threading.Thread(target=_encode, args=(out, job.eye_size, job.fps, pairs, failed), name="encode")
    encoder.start()
    drawn = 0
    try:
        vertices, owners, colours, indices = _mesh(job)
        program = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        program["light_direction"].value = job.light_direction_world
        program["ambient"].value = job.scene.light.ambient
        posed = ctx.buffer(reserve=len(vertices) * 24)
        vao = ctx.vertex_array(
            program,
            [(posed, "3f 3f", "in_position", "in_normal"), (ctx.buffer(colours.tobytes()), "3f", "in_color")],
            index_buffer=ctx.buffer(indices.astype(np.uint32).tobytes()),
            index_element_size=4,
        )
        quad = ctx.program(vertex_shader=_QUAD_VERTEX, fragment_shader=_QUAD_FRAGMENT)
        quad_vao = ctx.vertex_array(quad, [])
        picture = ctx.texture((width, height), 3)
        multisampled = ctx.framebuffer(
            [ctx.renderbuffer((width, height), 4, samples=SAMPLES)],
            ctx.depth_renderbuffer((width, height), samples=SAMPLES),
        )
        resolved = ctx.framebuffer([ctx.renderbuffer((width, height), 4)])
        view_projections = [
            (eye.projection(job.scene.near_m, job.scene.far_m) @ eye.view()).T.astype("f4").tobytes()
            for eye in job.eyes
        ]
        behind = _backgrounds(background, start, stop) if background is not None else None
        clear = job.scene.output.background_rgb
        for _, matrices in job.frame_matrices(start, stop):
            if failed:
                break
            posed.write(_pose(vertices, owners, matrices).tobytes())
            movie = next(behind) if behind is not None else None
            pair = []
            for eye, view_projection in enumerate(view_projections):
                multisampled.use()
                multisampled.clear(*clear, 1.0, depth=1.0)
                if movie is not None:
                    picture.write(movie[eye].tobytes())
                    picture.use(0)
                    quad_vao.render(moderngl.TRIANGLES, vertices=3)
                ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
                program["view_projection"].write(view_projection)
                vao.render(moderngl.TRIANGLES)
                ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
                ctx.copy_framebuffer(resolved, multisampled)
                rgb = np.frombuffer(resolved.read(components=3, alignment=1), dtype=np.uint8)
                pair.append(np.ascontiguousarray(rgb.reshape(height, width, 3)[::-1]))
            pairs.put(pair)
            drawn += 1
    finally:
        pairs.put(None)
        encoder.join()
        ctx.release()
    if failed:
        raise failed[0]
    return drawn
