"""Label-free checks of stage 1 + mapper on real photographs, as stills with no neutral; prints JSON.

    .venv/bin/python benchmarks/photos.py --mapper graphs/rigs/facs50/mapper.onnx [--mapper OLD.onnx ...]
        [--photo graphs/media/astronaut.jpg ...] [--smile AU12_L,AU12_R]

Each photo is read as `graphs/stills_to_rig.yaml` reads it (image mode, face mesh mirror averaging, no
neutral image), by each mapper's own stage 1, with the still-neutral fit on (the default) and off (the
generic face). Per photo and mapper:
- `mean`, `max` and the three largest weights (a near-neutral face should give small weights);
- `smile` (the `--smile` shapes' mean) and `others_max` (the largest weight of every other shape),
  for a smiling photo;
- `mirror`: the mean |w(flipped photo) - side-swapped w(photo)| (names ending _L/_R, Left/Right swapped);
- `brightness` and `scale`: the mean |w - w(photo)| with the photo 30 % darker / brighter and the face
  0.8x / 1.2x as large (the canvas kept).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def swapped_index(names: tuple[str, ...]) -> np.ndarray:
    """For each shape, the index of its left-right partner (itself when it has none)."""
    pairs = (("_L", "_R"), ("Left", "Right"))
    index = {n: i for i, n in enumerate(names)}
    out = np.arange(len(names))
    for i, name in enumerate(names):
        for a, b in pairs:
            for x, y in ((a, b), (b, a)):
                if name.endswith(x) and name[:-len(x)] + y in index:
                    out[i] = index[name[:-len(x)] + y]
    return out


def rescaled(image: np.ndarray, factor: float) -> np.ndarray:
    h, w = image.shape[:2]
    matrix = cv2.getRotationMatrix2D((w / 2, h / 2), 0, factor)
    return cv2.warpAffine(image, matrix, (w, h), borderMode=cv2.BORDER_REPLICATE)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mapper", action="append", required=True)
    parser.add_argument("--photo", action="append", default=None)
    parser.add_argument("--smile", default="AU12_L,AU12_R")
    args = parser.parse_args()
    from facegraph.plugins.mappers.mapper_files import load_onnx_mapper
    from facegraph.plugins.training.stage1 import Stage1
    from facegraph.plugins.training.trainer import DataOptions, regressor_for

    photos = args.photo or [str(ROOT / "graphs" / "media" / "astronaut.jpg")]
    out: dict = {"photos": photos, "results": {}}
    for path in args.mapper:
        mapper = load_onnx_mapper(path)
        names = tuple(mapper.output_names)
        swap = swapped_index(names)
        smile = [names.index(n) for n in args.smile.split(",") if n in names]
        regressor = regressor_for(mapper.regressor, DataOptions())
        if regressor is None:
            sys.exit(f"benchmarks: {path}: no registered stage 1 gives its coefficient set {mapper.regressor!r}")
        for still in (True, False):
            stage1 = Stage1.create(regressor, mirror=mapper.trained_mirror is True, pose=False, still_neutral=still)

            def weights(image):
                values = stage1.from_image(image)
                return None if values is None else np.clip(mapper.run(values), 0, 1)

            rows = {}
            for photo in photos:
                image = cv2.imread(photo)
                base = weights(image)
                if base is None:
                    rows[photo] = "no face"
                    continue
                flipped = weights(cv2.flip(image, 1))
                changes = {}
                for key, variant in (("darker_30", np.clip(image * 0.7, 0, 255).astype(np.uint8)),
                                     ("brighter_30", np.clip(image * 1.3, 0, 255).astype(np.uint8)),
                                     ("scale_0.8", rescaled(image, 0.8)), ("scale_1.2", rescaled(image, 1.2))):
                    w = weights(variant)
                    changes[key] = None if w is None else round(float(np.abs(w - base).mean()), 4)
                top = np.argsort(base)[::-1][:3]
                others = [i for i in range(len(names)) if i not in smile]
                rows[photo] = {
                    "mean": round(float(base.mean()), 4), "max": round(float(base.max()), 4),
                    "top": {names[i]: round(float(base[i]), 3) for i in top},
                    "smile": round(float(base[smile].mean()), 4) if smile else None,
                    "others_max": round(float(base[others].max()), 4),
                    "mirror": None if flipped is None else round(float(np.abs(flipped - base[swap]).mean()), 4),
                    "changes": changes}
            out["results"][f"{path} [{regressor}, still_neutral {'on' if still else 'off'}]"] = rows
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
