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
    start_dofs,
    track_hand,
)  # fmt: skip
from authoring.tracking.handfit.sequence import RESIDUAL_SCALE_PX, _forward_share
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


def test_the_blend_leans_towards_the_sweep_that_explains_the_images_better() -> None:
    def fit(residual_px: float) -> FrameFit:
        return FrameFit(frame=5, dofs_rad=np.zeros(3), world_from_model=np.eye(4), residual_px=residual_px,
                        unsure=False, evaluations=1)  # fmt: skip

    for nearness in (0.25, 0.5, 0.8):
        assert _forward_share(nearness, fit(1.2), fit(1.2)) == pytest.approx(nearness)  # equal: nearness alone
        better, worse = _forward_share(nearness, fit(1.0), fit(1.3)), _forward_share(nearness, fit(1.3), fit(1.0))
        assert nearness < better < 1.0 and 0.0 < worse < nearness
        assert better == pytest.approx(1.0 - _forward_share(1.0 - nearness, fit(1.3), fit(1.0)))  # symmetric
    # a sweep 7 scales worse than the other counts under 1% even next to its own keyframe
    assert _forward_share(0.8, fit(1.0 + 7 * RESIDUAL_SCALE_PX), fit(1.0)) < 0.01


def test_the_mask_keeps_skin_over_a_background_of_nearly_its_colour() -> None:
    # the plate: black on the left, nearly the skin's colour on the right; the hand: a skin bar across both
    plate = np.zeros((60, 120, 3), dtype=np.uint8)
    plate[:, 60:] = (200, 165, 140)
    image = plate.copy()
    image[20:40, 20:100] = (225, 180, 150)  # a difference of 225 over the black, 25 over the rest
    mask = observe(0, "left", image, plate).mask
    assert mask[20:40, 20:100].all()  # the low-contrast half too, where half the median (112) would cut it
    outside = np.ones_like(mask)
    outside[19:41, 19:101] = False
    assert not mask[outside].any()  # and no wider than the bar on either side


def test_a_keyframe_starts_from_the_ik_of_its_marks_with_the_wrist_at_rest(scene: dict) -> None:  # type: ignore[type-arg]
    model, cams, dofs, roots = scene["model"], scene["cams"], scene["dofs"], scene["roots"]
    surface = HandSurface(model)
    tips = _tips(surface, dofs[2], roots[2])
    anchors = tuple(Anchor(tip=t, eye=e, uv=tuple(cams[e].project(tips[t][None])[0])) for t in range(5) for e in (0, 1))
    root = RootPose.from_matrix(roots[2])
    start = start_dofs(surface, cams, Keyframe(frame=2, anchors=anchors, root=root), root)
    held = np.setdiff1d(np.arange(len(model.dofs.names)), surface.fitted)
    assert len(held) == 2 and np.array_equal(
        start[held], model.dofs.rest()[held]
    )  # the root turns the hand, not the wrist
    assert np.linalg.norm(_tips(surface, start, roots[2]) - tips, axis=1).max() < 0.003  # the IK still meets the marks


def test_the_coupling_prior_names_each_fingers_joints_and_not_the_thumbs(scene: dict) -> None:  # type: ignore[type-arg]
    surface = HandSurface(scene["model"])
    names = [surface.model.dofs.names[j] for j in surface.fitted]
    pairs = [(names[a], names[b]) for a, b in surface.coupled]
    fingers = ("index", "middle", "ring", "pinky")
    assert pairs == [(f"r_{f}_flexion2", f"r_{f}_flexion3") for f in fingers]
