"""Small ImGui helpers the workbench's views share: widgets that remember where they were drawn (so
a script can click them by label), colours, shapes in window coordinates, fixed-place windows."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from imgui_bundle import imgui

from authoring.workbench.labels import GAP_PX, Box, place_labels
from authoring.workbench.overlays import Shape
from authoring.workbench.views import Rect

__all__ = ["FIXED", "button", "choose", "colour", "draw_shapes", "place", "record", "strip_area"]

FIXED = (
    imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_collapse
    | imgui.WindowFlags_.no_saved_settings | imgui.WindowFlags_.no_bring_to_front_on_focus
)  # fmt: skip


def record(items: dict[str, tuple[float, float, float, float]], label: str) -> None:
    """Remember the last widget's rectangle under its visible label (the part before '##')."""
    low, high = imgui.get_item_rect_min(), imgui.get_item_rect_max()
    items[label.split("##")[0] or label] = (low.x, low.y, high.x, high.y)


def button(items: dict[str, tuple[float, float, float, float]], label: str, *, enabled: bool = True) -> bool:
    """A button that scripts can find by label; a disabled one is drawn greyed and never fires."""
    if not enabled:
        imgui.begin_disabled()
    pressed = imgui.button(label)
    if not enabled:
        imgui.end_disabled()
    record(items, label)
    return pressed and enabled


def choose(
    items: dict[str, tuple[float, float, float, float]], label: str, options: Sequence[str], current: int
) -> int | None:
    """A combo box that scripts can open (`label`) and pick from (`label option`); the index chosen, or None."""
    chosen = None
    opened = imgui.begin_combo(label, options[current], imgui.ComboFlags_.height_largest)
    record(items, label)
    if opened:
        for i, option in enumerate(options):
            if imgui.selectable(f"{option}##{label}_{i}", i == current)[0] and i != current:
                chosen = i
            record(items, f"{label} {option}")
        imgui.end_combo()
    return chosen


def colour(rgba: Sequence[float]) -> int:
    return int(imgui.get_color_u32(imgui.ImVec4(rgba[0], rgba[1], rgba[2], rgba[3])))


def strip_area(background: Sequence[float]) -> tuple[imgui.ImVec2, float, float, imgui.ImDrawList]:
    """A timeline strip from the cursor to the window's right edge, one frame high, its background
    filled: its top-left corner, width, height and the draw list to draw on it."""
    low, avail = imgui.get_cursor_screen_pos(), imgui.get_content_region_avail()
    width, height = avail.x, imgui.get_frame_height()
    draw = imgui.get_window_draw_list()
    draw.add_rect_filled((low.x, low.y), (low.x + width, low.y + height), colour(background))
    return low, width, height, draw


def place(title: str, rect: Rect, body: Callable[[], None], *, flags: int = 0) -> None:
    """A window fixed at `rect`, its contents drawn by `body`."""
    imgui.set_next_window_pos((rect.x, rect.y))
    imgui.set_next_window_size((rect.w, rect.h))
    if imgui.begin(title, None, FIXED | flags)[0]:
        body()
    imgui.end()


def draw_shapes(
    draw: imgui.ImDrawList,
    shapes: Sequence[Shape],
    to_window: Callable[[Sequence[tuple[float, float]]], list[tuple[float, float]]],
    bounds: Rect | None = None,
) -> list[tuple[str, Box]]:
    """Draw overlay shapes whose points `to_window` maps into window coordinates; the texts go where
    `place_labels` puts them (inside `bounds` where there is room). Returns each text and its box."""
    texts: list[tuple[Shape, tuple[float, float]]] = []
    for shape in shapes:
        points = to_window(shape.points)
        col = colour(shape.color)
        if shape.kind == "line" and len(points) == 2:
            draw.add_line(points[0], points[1], col, shape.size)
        elif shape.kind == "polyline" and len(points) > 1:
            draw.add_polyline([imgui.ImVec2(x, y) for x, y in points], col, shape.size, 0)
        elif shape.kind == "circle":
            draw.add_circle(points[0], shape.size, col, 0, 1.5)
        elif shape.kind == "dot":
            draw.add_circle_filled(points[0], shape.size, col)
        elif shape.kind == "cross":
            x, y = points[0]
            s = shape.size
            draw.add_line((x - s, y - s), (x + s, y + s), col, 1.5)
            draw.add_line((x - s, y + s), (x + s, y - s), col, 1.5)
        elif shape.kind == "text" and points and (bounds is None or bounds.contains(*points[0])):
            texts.append((shape, points[0]))  # labels of points out of view are left out
    sizes = [imgui.calc_text_size(shape.text) for shape, _ in texts]
    boxes = place_labels([a for _, a in texts], [(s.x, s.y) for s in sizes], bounds)
    for (shape, (x, y)), box in zip(texts, boxes, strict=True):
        col = colour(shape.color)
        near_x, near_y = min(max(x, box[0]), box[2]), min(max(y, box[1]), box[3])
        if abs(near_x - x) + abs(near_y - y) > 2 * GAP_PX:  # moved off its usual place: a line to its point
            draw.add_line((x, y), (near_x, near_y), col, 1.0)
        draw.add_text((box[0], box[1]), col, shape.text)
    return [(shape.text, box) for (shape, _), box in zip(texts, boxes, strict=True)]
