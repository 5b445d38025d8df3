"""Faces you can see: the shared face model and the OpenCV renderer."""

from __future__ import annotations

from streamer.face.model import FaceModel, clean_au, default_model, load_face_model
from streamer.face.render import render_face

__all__ = ["FaceModel", "clean_au", "default_model", "load_face_model", "render_face"]
