"""bodykit's exceptions: every error it raises is a :class:`Error`, carrying the Rust error's message."""

from bodykit._native import C3dError, Error, FitError, ModelError, MoshError, ParameterError

__all__ = ["Error", "ParameterError", "ModelError", "C3dError", "MoshError", "FitError"]
