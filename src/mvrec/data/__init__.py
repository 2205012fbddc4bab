"""Data model (frames, models, sequences, estimates) and the readers and writers of file formats."""

from mvrec.data._estimate import UNKNOWN, ObjectEstimate, SceneEstimate
from mvrec.data._frame import Frame, FrameGroundTruth, ObjectGroundTruth, SceneEvent, Sequence
from mvrec.data._model import ContinuousSymmetry, ModelDatabase, ObjectModel
from mvrec.data._recognizer import Recognizer
from mvrec.geometry import CameraIntrinsics, PointCloud, TriangleMesh

__all__ = [
    "UNKNOWN",
    "CameraIntrinsics",
    "ContinuousSymmetry",
    "Frame",
    "FrameGroundTruth",
    "ModelDatabase",
    "ObjectEstimate",
    "ObjectGroundTruth",
    "ObjectModel",
    "PointCloud",
    "Recognizer",
    "SceneEstimate",
    "SceneEvent",
    "Sequence",
    "TriangleMesh",
]
