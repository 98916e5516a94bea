"""The workbench's window: glfw and moderngl for the window and its GL context, Dear ImGui
(`imgui-bundle`) for the widgets, drawn by moderngl (`imgui_gl`).

- `window`: the glfw window, its moderngl context, input as `events`;
- `script`: the event-injection hook (a scripted session of input events);
- `app`: the state of the window and its loop; `viewer` (layout, eye views, mouse actions),
  `panels` (the mode panels), `timeline`, `fitting` (the hand fit's rows and residual strip),
  `pose_render` (the model over the movie, renders in threads), `widgets` (shared ImGui helpers).

Importing this package needs nothing; `app` and the view modules need `imgui-bundle` (the
`workbench` extra). The logic they run lives in `authoring.workbench`, outside this package.
"""
