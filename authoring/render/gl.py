"""The stereo renderer: a `RenderJob`'s actors drawn offscreen (moderngl) through both eye cameras.

Both eyes are drawn into one multisampled 8-bit target (each sample the square root of linear light),
side by side, each through its own view and projection (principal point included, so a world point
lands on the pixel its camera model predicts), only inside the box that holds the actors in that eye.
A second pass makes the output inside each box: for every pixel it averages the samples of its eye's
drawing (with lens distortion: samples the resolved undistorted drawing where the distortion map
says, over the whole eye), lays the result over the background (a colour, or the recorded frame) in
linear light and writes sRGB, the image's top row first. Only the boxes are read back; every pixel
outside them is the background as it is (the recorded frame's bytes, or the colour's), which is what
the pass would have written there (an 8-bit sRGB value decoded and encoded again is the same value),
without llvmpipe passing over it. The same code runs on llvmpipe (EGL, no display) and on a GPU driver.

The renderer must be used from the thread that created its context (`create_context`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import moderngl
import numpy as np
from numpy.typing import NDArray

from authoring.errors import RenderError
from authoring.render import gil_free
from authoring.render.cameras import EyeCamera, EyeConstants, eye_constants
from authoring.render.gl_context import (
    GL_FRAMEBUFFER_SRGB,
    GL_SRGB8,
    GL_SRGB8_ALPHA8,
    bind_default_framebuffer,
    create_context,
    gl_rect,
    set_uniform,
    shader_source,
    uniform,
)
from authoring.render.job import Actor, RenderJob
from authoring.render.meshes import VERTEX_ATTRIBUTES, VERTEX_FORMAT, MaterialGroup, screen_box, srgb_to_linear

__all__ = ["RenderTimings", "StereoRenderer", "create_context"]

Frame = NDArray[np.uint8]


@dataclass(slots=True)
class RenderTimings:
    """Seconds spent drawing (commands until the GPU finished) and reading back, over `frames` frames."""

    frames: int = 0
    draw_s: float = 0.0
    read_s: float = 0.0


@dataclass(slots=True)
class _ActorGL:
    vbo: moderngl.Buffer
    ibo: moderngl.Buffer
    nodes: moderngl.Texture
    textures: dict[Path | int, moderngl.Texture] = field(default_factory=dict)  # a file, or a mesh's image by id
    vaos: dict[int, moderngl.VertexArray] = field(default_factory=dict)
    draws: list[tuple[moderngl.Program, moderngl.VertexArray, MaterialGroup, int]] = field(default_factory=list)


class StereoRenderer:
    """Draws frames of one job; `render(matrices, background)` -> (left, right) sRGB (H, W, 3) uint8."""

    def __init__(self, ctx: moderngl.Context, job: RenderJob) -> None:
        self.ctx = ctx
        self.job = job
        self.timings = RenderTimings()
        width, height = job.eye_size
        if 2 * width > ctx.info["GL_MAX_TEXTURE_SIZE"]:
            raise RenderError(f"render: two eyes of width {width} do not fit this GL's textures "
                              f"({ctx.info['GL_MAX_TEXTURE_SIZE']} pixels wide)")  # fmt: skip
        self._samples = min(job.scene.output.msaa, ctx.max_samples)
        self._software = "llvmpipe" in ctx.info["GL_RENDERER"]
        self._use_map = any(eye.has_distortion for eye in job.eyes)
        sizes = [eye.render_size for eye in job.eyes]
        self._regions = [(0, 0), (sizes[0][0], 0)]
        draw_size = (sizes[0][0] + sizes[1][0], max(sizes[0][1], sizes[1][1]))
        self._objects: list[Any] = []
        keep = self._objects.append
        bind_default_framebuffer(ctx)
        multisampled = self._samples > 1
        # 8-bit samples holding the square root of linear light (see actor.frag.glsl): cheaper than float
        # or sRGB targets on llvmpipe, which shades and stores every sample
        self._drawing = ctx.texture(draw_size, 4, samples=self._samples if multisampled else 0)
        depth = ctx.depth_renderbuffer(draw_size, samples=self._samples if multisampled else 0)
        self._draw_fbo = ctx.framebuffer([self._drawing], depth)
        for obj in (self._drawing, depth, self._draw_fbo):
            keep(obj)
        self._resolved: moderngl.Texture | None = None
        self._resolved_fbo: moderngl.Framebuffer | None = None
        if self._use_map:
            self._resolved = ctx.texture(draw_size, 4, dtype="f2")
            self._resolved.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._resolved_fbo = ctx.framebuffer([self._resolved])
            keep(self._resolved)
            keep(self._resolved_fbo)
            maps = [
                eye.distortion_map if eye.distortion_map is not None else _identity_map(job.eye_size)
                for eye in job.eyes
            ]
            self._map = ctx.texture(
                (2 * width, height), 2, np.ascontiguousarray(np.concatenate(maps, axis=1)).tobytes(), dtype="f4"
            )
            self._map.filter = (moderngl.NEAREST, moderngl.NEAREST)
            keep(self._map)
        self._output = ctx.texture((2 * width, height), 4, internal_format=GL_SRGB8_ALPHA8)
        self._out_fbo = ctx.framebuffer([self._output])
        self._background = ctx.texture((2 * width, height), 3, internal_format=GL_SRGB8)
        self._background.filter = (moderngl.NEAREST, moderngl.NEAREST)
        for obj in (self._output, self._out_fbo, self._background):
            keep(obj)
        self._programs: dict[tuple[bool, int, int], moderngl.Program] = {}
        self._solid = job.scene.output.background_stimulus is None
        red, green, blue = (float(c) for c in srgb_to_linear(job.scene.output.background_rgb))
        self._background_linear = (red, green, blue)
        defines = (
            f"#version 330\n#define SAMPLES {self._samples}\n#define USE_MAP {int(self._use_map)}\n"
            f"#define BACKGROUND {int(not self._solid)}\n"
        )
        self._post_program = ctx.program(
            vertex_shader=shader_source("post.vert.glsl"), fragment_shader=defines + shader_source("post.frag.glsl")
        )
        self._post_vao = ctx.vertex_array(self._post_program, [])
        self._resolve_vao: moderngl.VertexArray | None = None
        if self._use_map:
            samples = f"#version 330\n#define SAMPLES {self._samples}\n"
            resolve = ctx.program(
                vertex_shader=shader_source("post.vert.glsl"),
                fragment_shader=samples + shader_source("resolve.frag.glsl"),
            )
            uniform(resolve, "drawing").value = 0
            self._resolve_vao = ctx.vertex_array(resolve, [])
            keep(resolve)
            keep(self._resolve_vao)
        keep(self._post_program)
        keep(self._post_vao)
        self._setup_post()
        # an eye of the solid background, copied whole per frame: numpy fills an array with a 3-byte pixel
        # in 0.9-1.6 ms CPU an eye, copies one in 0.02
        self._solid_eye = np.empty((height, width, 3), dtype=np.uint8)
        self._solid_eye[...] = self._encoded_background()
        self._actors = [self._upload_actor(actor) for actor in job.actors]
        self._eyes = [eye_constants(eye, job.scene.near_m, job.scene.far_m) for eye in job.eyes]
        for program in self._programs.values():  # what no frame changes, set once (all programs exist by now)
            set_uniform(program, "node_matrices", 0)
            set_uniform(program, "albedo", 1)
            set_uniform(program, "light_direction", job.light_direction_world)
            set_uniform(program, "light_intensity", job.scene.light.intensity)
            set_uniform(program, "ambient", job.scene.light.ambient)

    def _setup_post(self) -> None:
        job, program = self.job, self._post_program
        uniform(program, "eye_size").value = job.eye_size
        uniform(program, "region_origin").value = self._regions
        uniform(program, "region_height").value = [eye.render_size[1] for eye in job.eyes]
        uniform(program, "drawing").value = 0
        if self._use_map:
            uniform(program, "distortion_map").value = 1
        if self._solid:
            uniform(program, "background_linear").value = self._background_linear
        else:
            uniform(program, "background").value = 2

    def _encoded_background(self) -> NDArray[np.uint8]:
        """The solid background's sRGB bytes as this GL encodes them (what a clear of the output writes)."""
        self._out_fbo.use()
        self.ctx.enable_direct(GL_FRAMEBUFFER_SRGB)
        self._out_fbo.clear(color=(*self._background_linear, 1.0), viewport=(0, 0, 1, 1))
        self.ctx.disable_direct(GL_FRAMEBUFFER_SRGB)
        pixel = np.empty(3, dtype=np.uint8)
        self._out_fbo.read_into(pixel, viewport=(0, 0, 1, 1), components=3, alignment=1)
        return pixel

    def _program(self, unlit: bool, texture_mode: int, skinning: int) -> moderngl.Program:
        """The actor program of one shading and skinning variant (compiled on first use)."""
        key = (unlit, texture_mode, skinning)
        if key not in self._programs:
            defines = f"#version 330\n#define UNLIT {int(unlit)}\n#define TEXTURE_MODE {texture_mode}\n"
            vertex = f"#version 330\n#define SKINNING {skinning}\n" + shader_source("actor.vert.glsl")
            program = self.ctx.program(vertex_shader=vertex, fragment_shader=defines + shader_source("actor.frag.glsl"))
            self._programs[key] = program
            self._objects.append(program)
        return self._programs[key]

    def _upload_actor(self, actor: Actor) -> _ActorGL:
        ctx, geometry = self.ctx, actor.geometry
        vbo = ctx.buffer(geometry.vertices.tobytes())
        ibo = ctx.buffer(geometry.indices.tobytes())
        if geometry.row_count > ctx.info["GL_MAX_TEXTURE_SIZE"]:
            raise RenderError(f"render: actor {actor.spec.name!r} has {geometry.row_count} nodes and skin joints; this GL "
                              f"holds at most {ctx.info['GL_MAX_TEXTURE_SIZE']}")  # fmt: skip
        nodes = ctx.texture((7, geometry.row_count), 4, dtype="f4")
        nodes.filter = (moderngl.NEAREST, moderngl.NEAREST)
        gl = _ActorGL(vbo=vbo, ibo=ibo, nodes=nodes)
        self._objects += [vbo, ibo, nodes]
        for group in geometry.groups:
            material = group.material
            mode = 0 if not group.textured else (1 if group.has_uv else 2)
            skinning = 0 if not group.skinned else (1 if actor.spec.skinning == "linear" else 2)
            program = self._program(material.shading == "unlit", mode, skinning)
            key = _texture_key(group)
            if key is not None and key not in gl.textures:
                gl.textures[key] = self._texture(material.texture) if group.image is None else self._upload(group.image)
                self._objects.append(gl.textures[key])
            if id(program) not in gl.vaos:
                gl.vaos[id(program)] = self._vertex_array(program, vbo, ibo)
            gl.draws.append((program, gl.vaos[id(program)], group, mode))
        return gl

    def _vertex_array(
        self, program: moderngl.Program, vbo: moderngl.Buffer, ibo: moderngl.Buffer
    ) -> moderngl.VertexArray:
        # attributes a variant does not use are compiled out: skip their bytes
        skips = {"4f": "16x", "3f": "12x", "2f": "8x", "1f": "4x"}
        parts = [(name, kind) for name, kind in zip(VERTEX_ATTRIBUTES, VERTEX_FORMAT.split(), strict=True)]
        layout = " ".join(kind if name in program else skips[kind] for name, kind in parts)
        used = [name for name, _ in parts if name in program]
        vao = self.ctx.vertex_array(program, [(vbo, layout, *used)], index_buffer=ibo, index_element_size=4)
        self._objects.append(vao)
        return vao

    def _texture(self, path: Path | None) -> moderngl.Texture:
        bgr = None if path is None else cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise RenderError(f"scene '{self.job.scene.path}': texture '{path}' is not an image OpenCV can read")
        return self._upload(np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8))

    def _upload(self, image: NDArray[np.uint8]) -> moderngl.Texture:
        """An sRGB (H, W, 3) image, top row first, as a mipmapped repeating texture."""
        rgb = np.ascontiguousarray(image[::-1])  # GL's first row is the bottom
        texture = self.ctx.texture((rgb.shape[1], rgb.shape[0]), 3, rgb.tobytes(), internal_format=GL_SRGB8)
        texture.repeat_x = texture.repeat_y = True
        texture.build_mipmaps()
        texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        return texture

    def render(
        self, matrices: list[NDArray[np.float32]], background: tuple[Frame, Frame] | None = None
    ) -> tuple[Frame, Frame]:
        """One stereo pair: `matrices` per actor (R, 7, 4) from `RenderJob.frame_matrices`."""
        ctx, job = self.ctx, self.job
        started = time.perf_counter()
        width, height = job.eye_size
        if background is None and not self._solid:
            raise RenderError(f"render: scene '{job.scene.path}' has a background movie: expected its frames")
        boxes = [self._box(eye, constants, matrices) for eye, constants in zip(job.eyes, self._eyes, strict=True)]
        # the output boxes: what the composite writes and the read-back reads; the map may read the drawing
        # anywhere, so with it an eye's box is the whole eye
        shown = [None if box is None else (0, 0, width, height) if self._use_map else box for box in boxes]
        if background is not None and not self._solid:  # each eye's rows of its box into its half (no copy)
            for index, (eye_frame, box) in enumerate(zip(background, shown, strict=True)):
                if box is not None:
                    rows = np.ascontiguousarray(eye_frame[box[1] : box[3]])
                    self._background.write(rows, viewport=(index * width, box[1], width, box[3] - box[1]))
        self._draw_fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        for gl, array in zip(self._actors, matrices, strict=True):
            gl.nodes.write(np.ascontiguousarray(array).tobytes())
        for origin, eye, constants, box in zip(self._regions, job.eyes, self._eyes, boxes, strict=True):
            if box is None:
                continue  # nothing of the scene in this eye: its drawing is not read either
            # only the box around the actors is cleared, drawn and composited: llvmpipe pays for every
            # sample of every pixel it touches
            self._draw_fbo.scissor = gl_rect(origin, eye.render_size[1], box)
            self._draw_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
            self._draw_fbo.viewport = (origin[0], origin[1], eye.render_size[0], eye.render_size[1])
            self._draw_eye(constants)
        self._draw_fbo.scissor = None  # type: ignore[assignment]  # None: the whole framebuffer (stubs lack it)
        if self._software:  # llvmpipe would wait for the drawing the passes sample holding the GIL: wait here
            gil_free.finish(ctx)
        ctx.disable(moderngl.CULL_FACE)
        ctx.disable(moderngl.DEPTH_TEST)
        if self._resolved_fbo is not None and self._resolved is not None and self._resolve_vao is not None:
            self._drawing.use(0)
            self._resolved_fbo.use()
            self._resolve_vao.render(moderngl.TRIANGLES, vertices=3)
            self._resolved.use(0)
            self._map.use(1)
        else:
            self._drawing.use(0)
        if not self._solid:
            self._background.use(2)
        self._out_fbo.use()
        ctx.enable_direct(GL_FRAMEBUFFER_SRGB)  # the sRGB output encodes what the pass writes
        for eye_index, box in enumerate(shown):
            if box is not None:
                self._out_fbo.scissor = (eye_index * width + box[0], box[1], box[2] - box[0], box[3] - box[1])
                self._post_vao.render(moderngl.TRIANGLES, vertices=3)
        self._out_fbo.scissor = None  # type: ignore[assignment]  # None: the whole framebuffer (stubs lack it)
        ctx.disable_direct(GL_FRAMEBUFFER_SRGB)
        gil_free.finish(ctx)
        drawn = time.perf_counter()
        left, right = (
            self._read_eye(index, box, None if background is None or self._solid else background[index])
            for index, box in enumerate(shown)
        )
        self.timings.frames += 1
        self.timings.draw_s += drawn - started
        self.timings.read_s += time.perf_counter() - drawn
        return left, right

    def _read_eye(self, index: int, box: tuple[int, int, int, int] | None, behind: Frame | None) -> Frame:
        """Eye `index` of the output: its box read back, the background's own pixels around it."""
        width, height = self.job.eye_size
        if box == (0, 0, width, height):
            frame = np.empty((height, width, 3), dtype=np.uint8)
        elif behind is not None:
            frame = np.array(behind, dtype=np.uint8, copy=True)
        else:
            frame = self._solid_eye.copy()
        if box is None:
            return frame
        u0, v0, u1, v1 = box
        viewport = (index * width + u0, v0, u1 - u0, v1 - v0)
        if u0 == 0 and u1 == width:  # whole rows are contiguous in the frame: read them in place
            self._out_fbo.read_into(frame[v0:v1], viewport=viewport, components=3, alignment=1)
        else:
            patch = np.empty((v1 - v0, u1 - u0, 3), dtype=np.uint8)
            self._out_fbo.read_into(patch, viewport=viewport, components=3, alignment=1)
            frame[v0:v1, u0:u1] = patch
        return frame

    def _draw_eye(self, eye: EyeConstants) -> None:
        ctx = self.ctx
        for program in self._programs.values():
            uniform(program, "view").write(eye.view)
            uniform(program, "projection").write(eye.projection)
            set_uniform(program, "camera_position", eye.position)
        for gl in self._actors:
            gl.nodes.use(0)
            for program, vao, group, mode in gl.draws:
                material = group.material
                set_uniform(program, "base_linear", group.base_linear)
                set_uniform(program, "roughness", material.roughness)
                set_uniform(program, "metallic", material.metallic)
                if mode:
                    gl.textures[_texture_key(group)].use(1)  # type: ignore[index]
                    set_uniform(program, "texture_repeat_per_m", 1.0 / material.texture_scale_m)
                if group.closed:
                    ctx.enable(moderngl.CULL_FACE)
                else:
                    ctx.disable(moderngl.CULL_FACE)
                vao.render(moderngl.TRIANGLES, vertices=group.index_count, first=group.first_index)

    def _box(
        self, eye: EyeCamera, constants: EyeConstants, matrices: list[NDArray[np.float32]]
    ) -> tuple[int, int, int, int] | None:
        """The drawing's pixel box (v down) that holds every actor in this eye, or None."""
        ox, oy = eye.render_offset
        return screen_box(
            [actor.geometry for actor in self.job.actors], matrices, constants.rotation, constants.centre,
            (eye.fx, eye.fy, eye.cx + ox, eye.cy + oy), eye.render_size, self.job.scene.near_m,
        )  # fmt: skip

    @property
    def renderer_name(self) -> str:
        return f"{self.ctx.info['GL_RENDERER']} ({self.ctx.info['GL_VERSION']})"

    def release(self) -> None:
        bind_default_framebuffer(self.ctx)
        for obj in reversed(self._objects):
            obj.release()
        self._objects.clear()


def _texture_key(group: MaterialGroup) -> Path | int | None:
    """Where a group's texture comes from: the material's file, else the meshes' own image."""
    if group.material.texture is not None:
        return group.material.texture
    return None if group.image is None else id(group.image)


def _identity_map(eye_size: tuple[int, int]) -> NDArray[np.float32]:
    width, height = eye_size
    v, u = np.mgrid[0:height, 0:width].astype(np.float32)
    return np.stack([u, v], axis=-1)
