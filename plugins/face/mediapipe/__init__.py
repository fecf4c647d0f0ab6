"""A numpy + OpenCV + LiteRT re-implementation of MediaPipe's FaceLandmarker task graph.

The model library, knowing nothing of graphs: the .task bundle (bundle.py), BlazeFace (anchors,
nms, blazeface), the 478-point mesh and its tracking loop (crops, facemesh, mirror_pairs,
landmark_smoothing), the blendshape model, and the geometry pipeline's head pose
(canonical_face, geometry_pipeline); pipeline.py runs it all as one object. The constants and
the MediaPipe source files they come from are in each module. The node modules are one folder up.
"""
