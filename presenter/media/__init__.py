"""The presenter's media: describe a stimulus, probe its files, decode it into per-eye frames.

    spec = spec_from_manifest("grasp-01.stim.toml")        # or spec_from_path (id, movie)
    decoder = open_stimulus(spec)                           # probed; decoding in worker threads
    decoder.description                                     # StimulusDescription: allocate from this
    frame = decoder.take(block=True)                        # EyeFrame(eye, index, planes) ... None

The decoder is a `EyeFrameSource`; `presenter.gpu` uploads from any EyeFrameSource (`ArraySource` holds
frames already in memory). Nothing here touches GL. Refusals are `StimulusError`s naming file and problem.
"""

from presenter.media.decode import StereoDecoder, open_stimulus
from presenter.media.frames import (
    EYES,
    ArraySource,
    ColorMatrix,
    ColorRange,
    Eye,
    EyeFrame,
    EyeFrameSource,
    PixelKind,
    PlaneFormat,
    StimulusDescription,
)
from presenter.media.layouts import CONVERTED_FORMATS, NATIVE_RGB_FORMATS, NATIVE_YUV_FORMATS, SplitPlan
from presenter.media.probe import ProbedStimulus, StreamProbe, probe
from presenter.media.spec import (
    LAYOUT_KINDS,
    StimulusSpec,
    spec_from_foreign,
    spec_from_manifest,
    spec_from_path,
)

__all__ = [
    "CONVERTED_FORMATS",
    "EYES",
    "LAYOUT_KINDS",
    "NATIVE_RGB_FORMATS",
    "NATIVE_YUV_FORMATS",
    "ArraySource",
    "ColorMatrix",
    "ColorRange",
    "Eye",
    "EyeFrame",
    "EyeFrameSource",
    "PixelKind",
    "PlaneFormat",
    "ProbedStimulus",
    "SplitPlan",
    "StereoDecoder",
    "StimulusDescription",
    "StimulusSpec",
    "StreamProbe",
    "open_stimulus",
    "probe",
    "spec_from_foreign",
    "spec_from_manifest",
    "spec_from_path",
]
