"""Face tracking and stage-1 regressors: BlazeFace, the 478-point face mesh, blendshapes, head pose.

mediapipe/ is the model library (a re-implementation of MediaPipe's FaceLandmarker task graph,
knowing nothing of graphs); the node modules here (detector_blazeface, landmarks_facemesh,
regressor_*) wrap it, with this family's own algorithms beside them (alignment, appearance,
neutral, still_neutral, track_ids). regressor.py is the public base of stage-1 regressors.
"""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_node_types():
    """This family's node types."""
    return imported(
        "facegraph.plugins.face.detector_blazeface:BlazeFaceNode",
        "facegraph.plugins.face.landmarks_facemesh:FaceMeshNode")


@hookimpl
def facegraph_regressors():
    """This family's stage-1 regressors."""
    return imported(
        "facegraph.plugins.face.regressor_appearance:AppearanceRegressor",
        "facegraph.plugins.face.regressor_blendshapes:BlendshapesRegressor",
        "facegraph.plugins.face.regressor_deep3d:Deep3DRegressor",
        "facegraph.plugins.face.regressor_geometry:GeometryRegressor",
        "facegraph.plugins.face.regressor_tddfa:TddfaRegressor")


@hookimpl
def facegraph_models():
    """MediaPipe's FaceLandmarker bundle, the model an empty `model` setting of a face node means."""
    return imported("facegraph.plugins.face.mediapipe.bundle:MODEL")
