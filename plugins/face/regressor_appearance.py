"""regressor.appearance: the geometric stage 1 plus the appearance of the aligned face crop.

The 1,434 landmark offsets of regressor.geometry, then 1,764 appearance values: the HOG of the
face crop aligned on the stable landmarks (appearance.py) minus the HOG of the neutral face's crop,
x 10 so both blocks are of order one. The neutral's appearance follows the same precedence as its
landmarks (captured, `neutral_image`, estimated from the stream, and with none of them the face's
own: no appearance change, so a still with no neutral is read by its landmarks alone). A capture
saves both in the calibration store. A new coefficient set (facegraph.geometry478+appearance): a
mapper trained on one stage 1 refuses the other in graph validation.
"""

from __future__ import annotations

import numpy as np

from facegraph.plugins.face.regressor import VIDEO

from facegraph.engine import Field, Schema

from facegraph.plugins.face.appearance import DIMENSIONS, LBP_DIMENSIONS, AlignedCrop, describe, describe_lbp
from facegraph.values.arkit import NAMES as SCORE_NAMES
from facegraph.plugins.face.neutral import generic_neutral
from facegraph.plugins.face.regressor_geometry import OFFSET_NAMES, GeometryRegressor

SET_NAME = "facegraph.geometry478+appearance"
LOOK_NAMES = tuple(f"h{i:04d}" for i in range(DIMENSIONS))
# the alternative measured against HOG (docs/stage1.md): its own coefficient set
LBP_SET = "facegraph.geometry478+lbp"
LBP_NAMES = tuple(f"b{i:03d}" for i in range(LBP_DIMENSIONS))
SCORES_SUFFIX = "+blendshapes52"
LOOK_SCALE = 10.0   # HOG bins are ~0.1 (L2-Hys blocks); offsets are percent of the face size, ~1


class AppearanceRegressor(GeometryRegressor):
    """Landmark offsets from a neutral face (1,434) and the HOG of the aligned crop minus the neutral's (1,764).

    Reads the frame and its landmarks. Neutral: captured (`calibration`), `neutral_image`, estimated
    (video mode) or none; meta["neutral"] says which. `scores: true` adds the 52 blendshape scores.
    """

    name = "appearance"
    needs = ("frame", "landmarks")
    coefficient_set = SET_NAME
    name_of_node = "regressor.appearance"
    config_schema = GeometryRegressor.config_schema | Schema(
        descriptor=Field(str, "hog", "the crop's descriptor: hog (the default, measured better) or lbp",
                         choices=("hog", "lbp")))

    @classmethod
    def set_name(cls, config) -> str:
        return (SET_NAME if config.descriptor == "hog" else LBP_SET) + (SCORES_SUFFIX if config.scores else "")

    @classmethod
    def names_for(cls, config) -> tuple[str, ...]:
        looks = LOOK_NAMES if config.descriptor == "hog" else LBP_NAMES
        return OFFSET_NAMES + looks + (tuple(SCORE_NAMES) if config.scores else ())

    def __init__(self, config, mode=VIDEO, node_id=""):
        self.crop = AlignedCrop(generic_neutral(config.model)[:, :2])
        self.look_names = LOOK_NAMES if config.descriptor == "hog" else LBP_NAMES
        self._describe = describe if config.descriptor == "hog" else describe_lbp
        super().__init__(config, mode, node_id)
        self.label = f"node '{node_id}'" if node_id else "regressor.appearance"

    def look(self, frame: np.ndarray | None, points: np.ndarray) -> np.ndarray:
        if frame is None:
            raise ValueError("regressor.appearance reads the frame, and none came with these landmarks")
        return self._describe(self.crop.cut(frame, points)) * LOOK_SCALE
