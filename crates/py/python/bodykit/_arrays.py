"""How arguments become the arrays the native module reads: float32/float64 numpy arrays pass
through untouched (the native side copies each once into its batch), anything else is
converted to float64 first; the result dtype follows numpy's promotion of the inputs."""

import numpy as np

from bodykit._errors import ParameterError

FLOATS = (np.float32, np.float64)


def as_float_array(name, value):
    """``value`` as a float32/float64 ndarray (``None`` stays ``None``), copying only when it is not one."""
    if value is None:
        return None
    if isinstance(value, np.ndarray) and value.dtype.type in FLOATS:
        return value
    if hasattr(value, "detach") and hasattr(value, "cpu"):  # a torch tensor
        value = value.detach().cpu().numpy()
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise ParameterError(f"`{name}`: not an array: {e}") from None
    if array.dtype.type in FLOATS:
        return array
    if not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise ParameterError(f"`{name}` must be numeric, got dtype {array.dtype}")
    return array.astype(np.float64)


def result_dtype(arrays, default):
    """float64 if any input is float64, else float32 if any is float32, else ``default``."""
    kinds = {a.dtype.type for a in arrays if a is not None}
    if np.float64 in kinds:
        return np.float64
    if np.float32 in kinds:
        return np.float32
    return np.dtype(default).type
