"""Data model (frames, models, sequences, estimates) and the readers and writers of file formats."""

from mvrec.data.estimate import UNKNOWN, ObjectEstimate, SceneEstimate
from mvrec.data.frame import Frame, FrameGroundTruth, ObjectGroundTruth, SceneEvent, Sequence
from mvrec.data.model import ContinuousSymmetry, ModelDatabase, ObjectModel
from mvrec.data.recognizer import Recognizer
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
