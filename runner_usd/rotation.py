"""Quaternions and rotation matrices, batched over any leading axes.

Quaternions are stored as ``(..., 4)`` float64 in **x y z w** order (the layout of
``Vt.QuatfArray.FromNumpy``); matrices are ``(..., 3, 3)`` acting on column vectors.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axis_angle", "quat_multiply", "quat_to_matrix", "matrix_to_quat", "hemisphere_align",
           "rot_z", "rot_x"]


def axis_angle(axis: int, angle) -> np.ndarray:
    """Quaternion for a rotation by ``angle`` (rad, any shape) about world axis 0, 1 or 2.

    Returns
    -------
    (*angle.shape, 4) float64, x y z w
    """
    angle = np.asarray(angle, dtype=np.float64)
    q = np.zeros(angle.shape + (4,))
    q[..., axis] = np.sin(angle / 2)
    q[..., 3] = np.cos(angle / 2)
    return q


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b (apply b, then a), (..., 4) x y z w."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) for unit quaternions (..., 4) x y z w."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) x y z w for rotation matrices (..., 3, 3) (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    shape = m.shape[:-2]
    a = m.reshape(-1, 9).T  # one contiguous row per matrix entry: m00 m01 m02 m10 ... m22
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = (np.ascontiguousarray(x) for x in a)
    tr = m00 + m11 + m22
    c = np.empty((4, 4, len(tr)))  # candidate, component, matrix; filled without temporaries
    sub, add = np.subtract, np.add
    sub(m21, m12, out=c[0, 0]), sub(m02, m20, out=c[0, 1]), sub(m10, m01, out=c[0, 2])
    add(tr, 1.0, out=c[0, 3])
    add(m00, 1.0, out=c[1, 0]), sub(c[1, 0], m11, out=c[1, 0]), sub(c[1, 0], m22, out=c[1, 0])
    add(m01, m10, out=c[1, 1]), add(m02, m20, out=c[1, 2]), sub(m21, m12, out=c[1, 3])
    add(m01, m10, out=c[2, 0]), add(m11, 1.0, out=c[2, 1]), sub(c[2, 1], m00, out=c[2, 1])
    sub(c[2, 1], m22, out=c[2, 1]), add(m12, m21, out=c[2, 2]), sub(m02, m20, out=c[2, 3])
    add(m02, m20, out=c[3, 0]), add(m12, m21, out=c[3, 1]), add(m22, 1.0, out=c[3, 2])
    sub(c[3, 2], m00, out=c[3, 2]), sub(c[3, 2], m11, out=c[3, 2]), sub(m10, m01, out=c[3, 3])
    cands = c
    best = np.argmax(np.stack([tr, m00, m11, m22]), axis=0)
    q = cands[best, :, np.arange(len(tr))]  # (N, 4)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return q.reshape(shape + (4,))


def hemisphere_align(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs so that successive quaternions along ``axis`` lie in the same hemisphere.

    q and −q are the same rotation; interpolators (and importers) take the short way only when
    neighbours have a non-negative dot product. Element i's sign is the running product of the
    signs of dot(q[k], q[k−1]) for k ≤ i (no loop over frames).
    """
    q = np.moveaxis(np.array(q, dtype=np.float64), axis, 0)
    if len(q) >= 2:
        step = np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0, -1.0, 1.0)
        sign = np.concatenate([np.ones((1,) + step.shape[1:]), np.cumprod(step, axis=0)])
        q = q * sign[..., None]
    return np.moveaxis(q, 0, axis)


def rot_z(angle) -> np.ndarray:
    """(..., 3, 3) rotation about z by ``angle`` rad (+: x toward y)."""
    return quat_to_matrix(axis_angle(2, angle))


def rot_x(angle) -> np.ndarray:
    """(..., 3, 3) rotation about x by ``angle`` rad (+: y toward z)."""
    return quat_to_matrix(axis_angle(0, angle))
