"""Face tracking and stage-1 regressors: BlazeFace, the 478-point face mesh, blendshapes, head pose.

mediapipe/ is the model library (a re-implementation of MediaPipe's FaceLandmarker task graph,
knowing nothing of graphs); the node modules here (detector_blazeface, landmarks_facemesh,
regressor_*) wrap it, with this family's own algorithms beside them (alignment, appearance,
neutral, still_neutral, track_ids). regressor.py is the public base of stage-1 regressors.
"""

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from facegraph.plugins.face.detector_blazeface import BlazeFaceNode
    from facegraph.plugins.face.landmarks_facemesh import FaceMeshNode
    return [BlazeFaceNode, FaceMeshNode]


@hookimpl
def facegraph_regressors():
    """This family's stage-1 regressors; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from facegraph.plugins.face.regressor_appearance import AppearanceRegressor
    from facegraph.plugins.face.regressor_blendshapes import BlendshapesRegressor
    from facegraph.plugins.face.regressor_deep3d import Deep3DRegressor
    from facegraph.plugins.face.regressor_geometry import GeometryRegressor
    from facegraph.plugins.face.regressor_tddfa import TddfaRegressor
    return [AppearanceRegressor, BlendshapesRegressor, Deep3DRegressor, GeometryRegressor, TddfaRegressor]


@hookimpl
def facegraph_models():
    """MediaPipe's FaceLandmarker bundle, the model an empty `model` setting of a face node means."""
    from facegraph.plugins.face.mediapipe.bundle import MODEL
    return [MODEL]
