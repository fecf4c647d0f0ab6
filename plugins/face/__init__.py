"""Face tracking and stage-1 regressors: BlazeFace, the 478-point face mesh, blendshapes, head pose.

A numpy + OpenCV + LiteRT re-implementation of MediaPipe's FaceLandmarker task graph
(the constants and their MediaPipe source files are in each module). The pure helpers
(anchors, crops, nms, geometry, pose, bundle) know nothing about the engine; the node
modules (detector_blazeface, landmarks_facemesh, regressor_*) wrap them.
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
    from facegraph.plugins.face.bundle import MODEL
    return [MODEL]
