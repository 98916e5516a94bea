"""The whole-hand fit (authoring.tracking.handfit): a known pose recovered from rasterised views, bad
input refused with one line naming the frame, and keys reduced within their tolerance."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.errors import TrackingError
from authoring.tracking.handfit import (
    Anchor,
    FitWeights,
    FrameFit,
    FrameInput,
    HandSurface,
    Keyframe,
    RootPose,
    TakeViews,
    fit_frame,
    fits_to_animation,
    observe,
    reduce_track,
    track_hand,
)  # fmt: skip
from tests.authoring.tracking import handscene

FRAMES = 4


@pytest.fixture(scope="module")
def scene() -> dict[str, object]:
    model = handscene.hand()
    cams = handscene.cameras()
    dofs, roots = handscene.grasp_poses(model, 60)
    dofs, roots = dofs[30 : 30 + FRAMES], roots[30 : 30 + FRAMES]
    back = handscene.plate()
    take = [handscene.rasterise(model, d, r, cams, back) for d, r in zip(dofs, roots, strict=True)]
    return {"model": model, "cams": cams, "dofs": dofs, "roots": roots, "plate": back, "take": take}


def _tips(surface: HandSurface, dofs: np.ndarray, root: np.ndarray) -> np.ndarray:
    return surface.kinematics.tips(dofs, root)[0]


def test_a_perturbed_pose_is_pulled_back_to_the_rendered_one(scene: dict) -> None:  # type: ignore[type-arg]
    model, cams, dofs, roots = scene["model"], scene["cams"], scene["dofs"], scene["roots"]
    surface = HandSurface(model)
    rng = np.random.default_rng(5)
    truth_tips = _tips(surface, dofs[2], roots[2])
    anchors = tuple(Anchor(tip=t, eye=e, uv=tuple(cams[e].project(truth_tips[t][None])[0] + rng.normal(0, 0.3, 2)))
                    for t in range(5) for e in (0, 1))  # fmt: skip
    x_true = surface.vector(dofs[2])
    noise = np.concatenate(
        [rng.normal(0, np.radians(2), 3), rng.normal(0, 0.003, 3), rng.normal(0, np.radians(10), len(surface.fitted))]
    )
    start = np.clip(x_true + noise, surface.lower, surface.upper)
    views = TakeViews(scene["take"], [scene["plate"]])(2)
    data = FrameInput(frame=2, views=views, reference=RootPose.from_matrix(roots[2]), held_rad=dofs[2], prediction=start,
                      rest=model.dofs.rest()[surface.fitted], anchors=anchors)  # fmt: skip
    loose = FitWeights(prior_rotation_rad=np.radians(20), prior_position_m=0.03, prior_dof_rad=np.radians(30))
    fit = fit_frame(surface, cams, data, loose, max_evaluations=30)
    before = np.linalg.norm(_tips(surface, *surface.unpack(start[None], data.reference, dofs[2])) - truth_tips, axis=1)
    after = np.linalg.norm(_tips(surface, fit.dofs_rad, fit.world_from_model) - truth_tips, axis=1)
    # stated tolerance, from a start whose worst tip is 10-50 mm away: the worst tip ends within 15 mm
    # and a third of where it started, the median tip within 6 mm (at these 384x144 eyes a 0.3 px
    # click moves a tip about 3 mm in depth; the fit is not better than that yet)
    assert before.max() > 0.01
    assert after.max() < min(0.015, before.max() / 3), after
    assert np.median(after) < 0.006, after
    assert fit.residual_px < 1.5 and not fit.unsure


def test_a_short_take_is_tracked_from_its_first_pose(scene: dict) -> None:  # type: ignore[type-arg]
    model, cams, dofs, roots = scene["model"], scene["cams"], scene["dofs"], scene["roots"]
    surface = HandSurface(model)
    first = RootPose.from_matrix(roots[0])
    track = track_hand(surface, cams, TakeViews(scene["take"], [scene["plate"]]), range(FRAMES), dofs[0], first,
                       [Keyframe(frame=0, anchors=(), root=first)])  # fmt: skip
    assert track.error is None and [f.frame for f in track.fits] == list(range(FRAMES))
    for f in track.fits:
        error = np.linalg.norm(
            _tips(surface, f.dofs_rad, f.world_from_model) - _tips(surface, dofs[f.frame], roots[f.frame]), axis=1
        )
        assert error.max() < 0.008, (f.frame, error)  # stated tolerance: 8 mm over four frames with no marks


@pytest.mark.parametrize("bad", ["size", "exposure", "no hand"])
def test_bad_plates_are_refused_with_one_line_naming_the_frame(scene: dict, bad: str) -> None:  # type: ignore[type-arg]
    image = scene["take"][1][0]
    plate = scene["plate"][0]
    if bad == "size":
        plate = plate[:-2]
    elif bad == "exposure":
        plate = np.clip(plate.astype(np.int16) + 40, 0, 255).astype(np.uint8)
    else:
        image = plate.copy()
    with pytest.raises(TrackingError) as raised:
        observe(1, "left", image, plate)
    line = str(raised.value)
    assert "\n" not in line and line.startswith("frame 1 left eye: ")
    assert {"size": "recording's size", "exposure": "exposure", "no hand": "does not see the hand"}[bad] in line


def test_a_frame_without_the_hand_stops_the_track_and_the_frames_before_are_kept(scene: dict) -> None:  # type: ignore[type-arg]
    model, cams, dofs, roots = scene["model"], scene["cams"], scene["dofs"], scene["roots"]
    surface = HandSurface(model)
    first = RootPose.from_matrix(roots[0])
    take = list(scene["take"])
    take[3] = scene["plate"]  # the hand has left both views
    track = track_hand(surface, cams, TakeViews(take, [scene["plate"]]), range(FRAMES), dofs[0], first,
                       [Keyframe(frame=0, anchors=(), root=first)])  # fmt: skip
    assert track.error is not None and "\n" not in track.error
    assert track.error.startswith("frame 3 left eye: the camera does not see the hand")
    assert [f.frame for f in track.fits] == [0, 1, 2]


def test_a_track_reduces_to_few_keys_within_the_tolerance() -> None:
    times = np.arange(101) / 50.0
    values = 0.6 * np.sin(2.0 * times) + 0.2 * np.sin(5.0 * times)
    tolerance = np.radians(0.5)
    track = reduce_track(times, values, tolerance)
    assert np.max(np.abs(track.sample(times) - values)) <= tolerance
    assert 3 <= len(track.times_s) <= 15


def test_fits_become_an_animation_whose_every_frame_is_within_the_tolerance(scene: dict) -> None:  # type: ignore[type-arg]
    model, dofs, roots = scene["model"], scene["dofs"], scene["roots"]
    handscene_dofs, handscene_roots = handscene.grasp_poses(model, 40)
    fits = [FrameFit(frame=k, dofs_rad=d, world_from_model=r, residual_px=0.5, unsure=False, evaluations=1)
            for k, (d, r) in enumerate(zip(handscene_dofs, handscene_roots, strict=True))]  # fmt: skip
    animation = fits_to_animation(model, fits, fps=50.0, tolerance_rad=np.radians(0.5), tolerance_m=0.0005)
    samples = animation.frames(model)
    assert np.max(np.abs(samples.dofs_rad - handscene_dofs)) <= np.radians(0.5) + 1e-9
    assert np.max(np.linalg.norm(samples.positions_m - handscene_roots[:, :3, 3], axis=1)) <= 0.0005 + 1e-9
    assert sum(len(t.times_s) for t in animation.dofs.values()) < 0.25 * 40 * len(model.dofs)
    assert dofs.shape[0] == FRAMES and roots.shape[0] == FRAMES


def test_should_stop_ends_the_track_at_a_frame_boundary_with_the_fits_made(scene: dict) -> None:  # type: ignore[type-arg]
    model, cams, dofs, roots = scene["model"], scene["cams"], scene["dofs"], scene["roots"]
    surface, first = HandSurface(model), RootPose.from_matrix(roots[0])
    views = TakeViews(scene["take"], [scene["plate"]])
    fitted = [0]

    def tick() -> None:
        fitted[0] += 1

    # stopped in the backward sweep, after its first fit (frame FRAMES - 2): every frame has its forward fit
    track = track_hand(surface, cams, views, range(FRAMES), dofs[0], first, [Keyframe(frame=0, anchors=(), root=first)],
                       tick=tick, should_stop=lambda: fitted[0] >= FRAMES + 1)  # fmt: skip
    assert track.stopped and track.error is None and [f.frame for f in track.fits] == list(range(FRAMES))
    assert fitted[0] == FRAMES + 1  # no frame fitted after the stop
    asked = [0]

    def never_started() -> bool:
        asked[0] += 1
        return True

    before = track_hand(surface, cams, views, range(FRAMES), dofs[0], first, [], should_stop=never_started)
    assert before.stopped and before.fits == () and asked == [1]
