"""The authoring workbench: the paper's interactive environment (its Figure 3) as a desktop program.

Two layers. The pure one, importable without a display or a GUI toolkit:

- `actions` (source movie, calibration matches and cameras, feature marks and propagation) and
  `posing` (model, pose at a frame, keys, time warp, retarget, snaps, live IK): functions of a
  `Project` calling the library, each the same call an `authoring` command makes;
- `fit_action` (*Fit hand*, *Re-fit neighbours*: the model fitted to both eyes, its keys merged into
  the project) and `fit_record` (the fit's plate and per-frame residuals, kept in the project);
- `animation_section`: the project's animation section and key edits; `target`: the calibration object file;
- `curve_view` (a track's curve, keys and handles in window pixels, in its unit, and what a pointer
  picks there), `root_curves` (the root's position axes in millimetres, its orientation's Euler
  angles), `curve_edits` (keys moved and scaled in value, a handle's tangent) and `warps` (the time
  warp by a curve and the motion warp of `authoring warp`, on the project's keys);
- `history`: undo/redo as a stack of project states, and the `Session` that saves every change;
- `frames` (the viewer's decode-ahead cache), `views` (zoom, pan, orthographic views),
  `overlays` (what each mode draws over the images), `gizmo` (wrist drags, 6-DOF steps),
  `spacemouse` (the optional 6-DOF backend), `scene` (a project's render scene).

The GUI (`authoring.workbench.gui`: glfw, moderngl and Dear ImGui through `imgui-bundle`, the
optional `workbench` extra) is a thin view over them; `authoring workbench PROJECT` opens it.
"""

from authoring.workbench.history import History, Session

__all__ = ["History", "Session"]
