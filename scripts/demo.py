"""The end-to-end demo: author a tagged stereo stimulus, load it as the presenter does, prove every frame.

1. authoring writes the test-pattern stimulus (the paper's case: 10 s, 50 fps, 768x288 per eye, M-JPEG
   two-stream Matroska) into a catalog folder, with its manifest and frame checksums;
2. the presenter's decoder reads it back through the catalog (checksums verified) and every eye-frame's
   tag is decoded: each eye must carry its own eye and its own frame index;
3. the presenter preloads it onto the GPU (offscreen EGL) and composes sampled frames into the offscreen
   rig's buffers; each buffer is read back and its tag decoded.

Run through `bash scripts/demo.sh` (sets everything up first). Exit status 0 only if everything verified.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from presenter.media import open_stimulus, spec_from_catalog
from protocol.testpattern import decode_tag

ROOT = Path(__file__).resolve().parents[1]
STIMULUS_ID = "testpattern"


def author(catalog: Path, frames: int) -> None:
    subprocess.run(
        [sys.executable, "-m", "authoring", "testpattern", "--catalog", str(catalog), "--id", STIMULUS_ID,
         "--frames", str(frames), "--overwrite"],
        check=True,
    )  # fmt: skip


def verify_decoded(catalog: Path) -> int:
    decoder = open_stimulus(spec_from_catalog(catalog, STIMULUS_ID))
    counts = {"left": 0, "right": 0}
    bad: list[str] = []
    try:
        while (frame := decoder.take(block=True)) is not None:
            tag = decode_tag(np.ascontiguousarray(frame.planes[0]))  # the luma plane carries the tag
            if (tag.eye, tag.index) != (frame.eye, frame.index):
                bad.append(f"{frame.eye} frame {frame.index} carries {tag.eye} frame {tag.index}")
            counts[frame.eye] += 1
    finally:
        decoder.close()
    description = decoder.description
    print(
        f"decoded {STIMULUS_ID!r} through the catalog: {counts['left']} left + {counts['right']} right frames, "
        f"{description.fps:g} fps, checksums verified, tags of every eye-frame "
        f"{'verified' if not bad else 'WRONG'}"
    )
    for line in bad[:10]:
        print(f"  {line}")
    return len(bad)


def verify_presented(catalog: Path, frames: int) -> int:
    done = subprocess.run(
        [sys.executable, "-m", "presenter", "snapshot", str(catalog / f"{STIMULUS_ID}.stim.toml"),
         "--rig", str(ROOT / "rigs" / "offscreen.toml"), "--frame", str(frames // 2), "--mode", "quad-buffer",
         "--out", str(catalog / "snapshot")],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if done.returncode != 0:
        print(f"presenter snapshot failed: {done.stderr.strip()}")
        return 1
    import cv2  # the PNGs the presenter wrote

    failures = 0
    for eye in ("left", "right"):
        image = cv2.cvtColor(cv2.imread(str(catalog / "snapshot" / f"{eye}.png")), cv2.COLOR_BGR2RGB)
        tag = decode_tag(image)
        ok = (tag.eye, tag.index) == (eye, frames // 2)
        failures += not ok
        print(f"presented frame {frames // 2} (quad-buffer, offscreen): {eye} buffer shows {tag.eye} frame {tag.index}"
              f" {'ok' if ok else 'WRONG'}")
    return failures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=500, help="frames per eye (default 500 = 10 s at 50 fps)")
    parser.add_argument("--out", type=Path, default=None, help="catalog folder to keep (default: a temporary one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="mirrorstim-demo-") as tmp:
        catalog = args.out or Path(tmp) / "catalog"
        author(catalog, args.frames)
        failures = verify_decoded(catalog)
        failures += verify_presented(catalog, args.frames)
    print("demo: PASS" if failures == 0 else f"demo: FAIL ({failures} problems)")
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
