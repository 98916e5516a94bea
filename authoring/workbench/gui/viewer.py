"""The workbench's window layout and its eye views: images, zoom and pan, clicks and drags per mode.

Layout: a toolbar (modes, undo, redo), the two eye views side by side (or the file browser, or the
curve view, `curves`, in their place) (with the three orthographic
views under them in the feature and pose modes), the mode's panel on the right (`panels`), the
timeline at the bottom (`timeline`). In an eye view the wheel zooms about the cursor and the middle
button (the right one outside the pose mode) pans; a left click is the mode's action:

- calibration: pairs the selected object point with the clicked pixel (`actions.add_match`);
- features: marks the feature there (`actions.mark`); its epipolar line then shows in the other view;
  on a mark of the frame, drags it or (a click) confirms it (`marking`);
- pose: a drag that starts on a tip moves that tip's goal (live IK follows), released on a feature's
  position it snaps the tip to it (`posing.snap`); a drag elsewhere moves the wrist (shift: in depth),
  a right drag turns it (shift: about the viewing axis) (`gizmo.drag_root`).
"""

from __future__ import annotations

import moderngl
import numpy as np
from imgui_bundle import imgui

from authoring.errors import AuthoringError
from authoring.model.fk import Kinematics
from authoring.tracking.marks import EYES, Eye
from authoring.workbench import actions, gizmo, overlays, posing, stereo
from authoring.workbench.gui import curves, files, marking, panels, timeline, toolbar
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.imgui_gl import ImGuiRenderer
from authoring.workbench.gui.pose_render import PoseView
from authoring.workbench.gui.widgets import colour, draw_shapes, place
from authoring.workbench.views import ORTHO_VIEWS, OrthoFrame, Rect

__all__ = ["Viewer"]

TOOLBAR_H, TIMELINE_H, SIDE_W = 38.0, 190.0, 360.0
TIP_PICK_PX, SNAP_PX = 10.0, 14.0


class Viewer:
    """Draws one frame of the whole window for `editor` and turns mouse input into its actions."""

    def __init__(self, editor: Editor, ctx: moderngl.Context, renderer: ImGuiRenderer, pose_view: PoseView) -> None:
        self.editor, self.renderer, self.pose_view = editor, renderer, pose_view
        self.ctx = ctx
        self.textures: list[moderngl.Texture] = []
        self.ids: list[int] = []
        self._shown: tuple[object, ...] = ()
        self._fit_textures()
        self.waiting = True
        self._drag: tuple[str, Eye, str | None] | None = None  # (root | goal, eye, tip)
        self._mark_drag: marking.MarkDrag | None = None
        self.kinematics = Kinematics(editor.model, nodes="tips")

    # ---- the frame --------------------------------------------------------------------------------
    def frame(self, width: int, height: int) -> None:
        editor = self.editor
        self._shortcuts()
        timeline.advance(editor)
        self._update_pose()
        self._upload()
        body_h = height - TOOLBAR_H - TIMELINE_H
        place(
            "##toolbar",
            Rect(x=0, y=0, w=width, h=TOOLBAR_H),
            lambda: toolbar.draw(editor),
            flags=imgui.WindowFlags_.no_title_bar,
        )
        place("Views", Rect(x=0, y=TOOLBAR_H, w=width - SIDE_W, h=body_h), self._views)
        title = {"calibration": "Calibration", "features": "Features", "pose": "Pose"}[editor.state.mode]
        place(title, Rect(x=width - SIDE_W, y=TOOLBAR_H, w=SIDE_W, h=body_h), lambda: panels.draw(editor))
        place("Timeline", Rect(x=0, y=height - TIMELINE_H, w=width, h=TIMELINE_H), lambda: timeline.draw(editor))

    def _shortcuts(self) -> None:
        editor, io = self.editor, imgui.get_io()
        if io.want_text_input:
            return
        for key, mode in toolbar.MODE_KEYS.items():
            if imgui.is_key_pressed(key, False):
                editor.set(mode=mode, pending=None)
        if io.key_ctrl and imgui.is_key_pressed(imgui.Key.z, False):
            editor.redo() if io.key_shift else editor.undo()
        elif io.key_ctrl and imgui.is_key_pressed(imgui.Key.y, False):
            editor.redo()
        if imgui.is_key_pressed(imgui.Key.right_arrow):
            editor.go_to(editor.state.frame + 1)
        if imgui.is_key_pressed(imgui.Key.left_arrow):
            editor.go_to(editor.state.frame - 1)
        if imgui.is_key_pressed(imgui.Key.home, False) and not curves.hovered(editor):  # there: Frame all
            editor.go_to(0)
        if imgui.is_key_pressed(imgui.Key.end, False):
            editor.go_to(editor.frame_count - 1)
        if imgui.is_key_pressed(imgui.Key.space, False):
            timeline.toggle_play(editor)

    # ---- pictures ---------------------------------------------------------------------------------
    def _fit_textures(self) -> None:
        """Textures of the movie's eye size (another source movie may have another)."""
        size = self.editor.image_size
        if self.textures and self.textures[0].size == tuple(size):
            return
        self.release()
        self.textures = [self.ctx.texture(size, 3, alignment=1) for _ in EYES]
        for texture in self.textures:
            texture.filter = (moderngl.LINEAR, moderngl.NEAREST)  # zoomed in, a person sees the pixels
        self.ids = [self.renderer.register(t) for t in self.textures]
        self._shown = ()

    def _upload(self) -> None:
        editor = self.editor
        self._fit_textures()
        pair = editor.cache.get(editor.state.frame)
        self.waiting = pair is None
        if pair is None:
            return
        posed = (
            editor.state.mode == "pose" and actions.cameras_of(editor.project) is not None and editor.preview is None
        )
        key: tuple[object, ...] = (editor.state.frame, editor.state.stereo, posed, editor.pose if posed else None, editor.project if posed else None,
                                   editor.preview)  # fmt: skip
        if len(key) == len(self._shown) and all(a is b or a == b for a, b in zip(key, self._shown, strict=True)):
            return
        shown = pair if editor.preview is None else editor.preview
        if posed:
            try:
                shown = self.pose_view.draw(editor.project, editor.session.path, editor.model, editor.pose, pair)
            except AuthoringError as exc:
                editor.say(f"drawing the model: {exc}", error=True)
        shown = stereo.compose(editor.state.stereo, shown)
        for texture, image in zip(self.textures, shown, strict=True):
            texture.write(np.ascontiguousarray(image).tobytes(), alignment=1)
        self._shown = key

    def _update_pose(self) -> None:
        editor = self.editor
        if editor.state.mode != "pose":
            return
        cams = actions.cameras_of(editor.project)
        if editor.six_dof is not None and cams is not None:
            reading = editor.six_dof.read()
            if not reading.at_rest:
                dt = imgui.get_io().delta_time
                editor.pose = gizmo.apply_six_dof(cams[0], editor.pose, reading.translation, reading.rotation, dt)
                editor.pose_dirty = True
        if editor.pose_dirty and editor.state.live_ik:
            goals = {**posing.goals_at(editor.project, editor.state.frame), **editor.goals}
            if goals:
                try:
                    editor.pose, _ = posing.solve_in(editor.project, editor.model, editor.pose, goals)
                except AuthoringError as exc:
                    editor.say(f"IK: {exc}", error=True)
        editor.pose_dirty = False

    def tips(self) -> dict[str, np.ndarray]:
        """The model's tips (world metres) in the pose being edited."""
        if self.kinematics.model is not self.editor.model:  # the project changed the model
            self.kinematics = Kinematics(self.editor.model, nodes="tips")
        positions = self.kinematics.tips(self.editor.pose.dofs_rad, self.editor.pose.world_from_model()).reshape(-1, 3)
        return {name: positions[i] for i, name in enumerate(self.editor.model.tips)}

    # ---- the eye views ------------------------------------------------------------------------------
    def _views(self) -> None:
        editor = self.editor
        if files.draw(editor) or curves.draw(editor):  # the file browser or the curve view in their place
            return
        avail, origin = imgui.get_content_region_avail(), imgui.get_cursor_screen_pos()
        ortho_h = min(210.0, avail.y * 0.36) if editor.state.mode != "calibration" else 0.0
        gap, label_h = 8.0, imgui.get_text_line_height_with_spacing()
        panel_w, panel_h = (avail.x - gap) / 2, avail.y - ortho_h - label_h - gap
        for i, eye in enumerate(EYES):
            x = origin.x + i * (panel_w + gap)
            imgui.set_cursor_screen_pos((x, origin.y))
            state = "decoding..." if self.waiting else ""
            imgui.text(f"{eye} eye  frame {editor.state.frame}  zoom {editor.state.views[i].zoom:.2f}  {state}")
            panel = Rect(x=x, y=origin.y + label_h, w=panel_w, h=panel_h)
            editor.layout.panels[eye] = panel
            self._eye_view(i, eye, panel)
        if ortho_h:
            self._ortho(Rect(x=origin.x, y=origin.y + label_h + panel_h + gap, w=avail.x, h=ortho_h))

    def _eye_view(self, index: int, eye: Eye, panel: Rect) -> None:
        editor, io = self.editor, imgui.get_io()
        view = editor.state.views[index]
        imgui.set_cursor_screen_pos((panel.x, panel.y))
        flags = (
            imgui.ButtonFlags_.mouse_button_left
            | imgui.ButtonFlags_.mouse_button_right
            | imgui.ButtonFlags_.mouse_button_middle
        )
        imgui.invisible_button(f"##view_{eye}", (panel.w, panel.h), flags)
        hovered, active = imgui.is_item_hovered(), imgui.is_item_active()
        mouse, before = editor.mouse, editor.mouse_before
        uv = tuple(view.to_image(panel, editor.image_size, mouse)[0])
        scale = view.scale(panel, editor.image_size)
        moved = (mouse[0] - before[0], mouse[1] - before[1])
        delta = (moved[0] / scale, moved[1] / scale)
        if hovered and io.mouse_wheel:
            self._set_view(index, view.zoom_at(panel, editor.image_size, mouse, 1.25**io.mouse_wheel))
        pan_button = 2 if editor.state.mode == "pose" else 1
        if active and (imgui.is_mouse_down(2) or imgui.is_mouse_down(pan_button)) and (moved[0] or moved[1]):
            self._set_view(index, view.panned(*moved))
        if hovered and imgui.is_mouse_clicked(0):
            self._press(eye, (float(uv[0]), float(uv[1])))
        if self._mark_drag is not None and self._mark_drag.mark.eye == eye:
            self._mark_drag = marking.follow(editor, self._mark_drag, (float(uv[0]), float(uv[1])))
        if editor.state.mode == "pose":
            self._pose_drag(eye, (float(uv[0]), float(uv[1])), delta, active)
        self._draw_eye(index, eye, panel)

    def _set_view(self, index: int, view: object) -> None:
        views = list(self.editor.state.views)
        views[index] = view  # type: ignore[call-overload]
        self.editor.set(views=tuple(views))

    def _draw_eye(self, index: int, eye: Eye, panel: Rect) -> None:
        editor = self.editor
        view = editor.state.views[index]
        draw = imgui.get_window_draw_list()
        draw.push_clip_rect((panel.x, panel.y), (panel.x + panel.w, panel.y + panel.h), True)
        draw.add_rect_filled(
            (panel.x, panel.y), (panel.x + panel.w, panel.y + panel.h), colour((0.02, 0.02, 0.02, 1.0))
        )
        ox, oy = view.origin(panel, editor.image_size)
        s = view.scale(panel, editor.image_size)
        draw.add_image(
            imgui.ImTextureRef(self.ids[index]),
            (ox, oy),
            (ox + editor.image_size[0] * s, oy + editor.image_size[1] * s),
        )
        shapes = self._shapes(eye)
        editor.layout.labels[eye] = draw_shapes(
            draw,
            shapes,
            lambda pts: [tuple(p) for p in view.to_window(panel, editor.image_size, pts)] if pts else [],
            panel,
        )
        draw.pop_clip_rect()

    def _shapes(self, eye: Eye) -> list[overlays.Shape]:
        editor, state = self.editor, self.editor.state
        if state.mode == "calibration":
            return overlays.calibration_shapes(editor.project, eye, editor.target, residual_scale=state.residual_scale)
        if state.mode == "features":
            return overlays.feature_shapes(editor.project, eye, state.frame, self.editor.trajectories, selected=state.feature,
                                           pending=state.pending)  # fmt: skip
        camera = editor.project.camera(eye)
        if camera is None:
            return []
        goals = {**posing.goals_at(editor.project, state.frame), **editor.goals}
        return overlays.pose_shapes(camera, self.tips(), goals)

    # ---- mouse actions ------------------------------------------------------------------------------
    def _press(self, eye: Eye, uv: tuple[float, float]) -> None:
        editor, state = self.editor, self.editor.state
        if state.mode == "calibration":
            if editor.target is None:
                editor.say("calibration: no calibration object: start with --object OBJECT.json", error=True)
                return
            name, xyz = editor.target.names[state.point], editor.target.xyz[state.point]
            if editor.commit(
                f"matched point {name} in the {eye} eye",
                lambda p: actions.add_match(p, eye, xyz, uv, editor.image_size),
            ):
                editor.set(point=(state.point + 1) % len(editor.target.names))
        elif state.mode == "features":
            scale = state.views[EYES.index(eye)].scale(editor.layout.panels[eye], editor.image_size)
            self._mark_drag = marking.pick(editor, eye, uv, scale)
            if self._mark_drag is not None:
                return
            frame, feature = state.frame, state.feature
            if editor.commit(
                f"marked {feature} at frame {frame} in the {eye} eye",
                lambda p: actions.mark(p, feature, frame, eye, uv),
            ):
                other = actions.other_eye(eye)
                editor.set(pending=None if editor.project.marks.get(feature, frame, other) else (eye, uv))
        else:
            camera = editor.project.camera(eye)
            tip = None
            if camera is not None:
                near = {t: float(np.hypot(*(camera.project(x)[0] - uv))) for t, x in self.tips().items()}
                best = min(near, key=near.__getitem__, default=None)
                scale = editor.state.views[EYES.index(eye)].scale(editor.layout.panels[eye], editor.image_size)
                tip = best if best is not None and near[best] * scale <= TIP_PICK_PX else None
            self._drag = ("goal" if tip else "root", eye, tip)

    def _pose_drag(self, eye: Eye, uv: tuple[float, float], delta: tuple[float, float], active: bool) -> None:
        editor, io = self.editor, imgui.get_io()
        camera = editor.project.camera(eye)
        if camera is None:
            return
        if active and imgui.is_mouse_down(1) and (delta[0] or delta[1]):
            editor.pose = gizmo.drag_root(camera, editor.pose, delta, "roll" if io.key_shift else "rotate")
            editor.pose_dirty = True
        if self._drag is None or self._drag[1] != eye:
            return
        kind, _, tip = self._drag
        if imgui.is_mouse_down(0) and (delta[0] or delta[1]):
            if kind == "root":
                editor.pose = gizmo.drag_root(camera, editor.pose, delta, "depth" if io.key_shift else "move")
            elif tip is not None:
                depth = float(camera.depth(self.tips()[tip])[0])
                editor.goals = {**editor.goals, tip: gizmo.point_at_depth(camera, uv, depth)}
            editor.pose_dirty = True
        if imgui.is_mouse_released(0):
            self._drag = None
            if kind == "goal" and tip is not None:
                self._snap(eye, tip, uv)

    def _snap(self, eye: Eye, tip: str, uv: tuple[float, float]) -> None:
        editor = self.editor
        scale = editor.state.views[EYES.index(eye)].scale(editor.layout.panels[eye], editor.image_size)
        for name, traj in self.editor.trajectories.items():
            if isinstance(traj, str):
                continue
            at = (traj.uv_left if eye == "left" else traj.uv_right)[editor.state.frame]
            if np.hypot(*(at - np.asarray(uv))) * scale <= SNAP_PX:
                if editor.commit(f"snapped {tip} to {name}", lambda p, n=name: posing.snap(p, editor.model, tip, n)):  # type: ignore[misc]
                    editor.goals = {t: g for t, g in editor.goals.items() if t != tip}
                return

    # ---- the orthographic views -----------------------------------------------------------------------
    def _ortho(self, area: Rect) -> None:
        editor = self.editor
        curves = [t for t in self.editor.trajectories.values() if not isinstance(t, str)]
        tips = self.tips() if editor.state.mode == "pose" else {}
        goals = (
            {**posing.goals_at(editor.project, editor.state.frame), **editor.goals}
            if editor.state.mode == "pose"
            else {}
        )
        points = [c.xyz for c in curves] + [np.array(list(tips.values()) + list(goals.values())).reshape(-1, 3)]
        frame = OrthoFrame.around(np.concatenate(points) if points else np.zeros((0, 3)))
        draw = imgui.get_window_draw_list()
        gap = 8.0
        w = (area.w - 2 * gap) / 3
        for k, name in enumerate(ORTHO_VIEWS):
            panel = Rect(x=area.x + k * (w + gap), y=area.y, w=w, h=area.h)
            draw.add_rect_filled(
                (panel.x, panel.y), (panel.x + panel.w, panel.y + panel.h), colour((0.05, 0.06, 0.08, 1.0))
            )
            axes = {"front": "x right, y up", "side": "z right, y up", "top": "x right, z down"}[name]
            draw.add_text((panel.x + 4, panel.y + 2), colour((0.8, 0.8, 0.8, 1.0)), f"{name} ({axes})")
            draw.push_clip_rect((panel.x, panel.y), (panel.x + panel.w, panel.y + panel.h), True)
            shapes = []
            for curve in curves:
                colour_ = overlays.COLORS["selected" if curve.feature == editor.state.feature else "trajectory"]
                xy = frame.project(name, panel, curve.xyz)
                shapes.append(overlays.Shape(kind="polyline", points=tuple(map(tuple, xy)), color=colour_, size=1.5))
                here = frame.project(name, panel, curve.xyz[min(editor.state.frame, len(curve.xyz) - 1)])
                shapes.append(overlays.Shape(kind="dot", points=tuple(map(tuple, here)), color=colour_, size=3.0))
            for xyz in tips.values():
                shapes.append(overlays.Shape(kind="cross", points=tuple(map(tuple, frame.project(name, panel, xyz))),
                                             color=overlays.COLORS["tip"], size=4.0))  # fmt: skip
            for xyz in goals.values():
                shapes.append(overlays.Shape(kind="circle", points=tuple(map(tuple, frame.project(name, panel, xyz))),
                                             color=overlays.COLORS["goal"], size=5.0))  # fmt: skip
            draw_shapes(draw, shapes, lambda pts: list(pts))
            draw.pop_clip_rect()

    def release(self) -> None:
        for texture in self.textures:
            self.renderer.forget(texture)
            texture.release()
        self.textures = []
