"""Fourier-space influence coefficients of the periodic elastic half-space (docs/model.md §6).

The rubber fills ``z < 0`` below its rough surface; a rigid flat presses it from above.
Tractions on the rubber's surface: the pressure ``p`` (compressive, positive, pushing into the
solid) and the tangential traction ``q = (q_x, q_y)`` (the flat dragging the rubber).  Surface
displacements: ``w`` (into the solid, positive) and ``u = (u_x, u_y)``.  On a periodic
``ny x nx`` grid of pixel ``dx x dy`` the fields are pixel values; with ``k = (k_x, k_y)`` the
discrete wave vector and ``|k| = sqrt(k_x^2 + k_y^2)``::

    w^(k)   =  2 / (E* |k|) p^(k)                               E* = E / (1 - nu^2)
    u_i^(k) =  1 / (G |k|) (delta_ij - nu k_i k_j / |k|^2) q_j^(k)   G = E / (2 (1 + nu))
    w^(k)  += -i (1 - 2 nu) / (2 G) k_j / |k|^2 q_j^(k)          (coupling, optional)
    u_i^(k) += +i (1 - 2 nu) / (2 G) k_i / |k|^2 p^(k)

(the transforms of Boussinesq's ``w = P / (pi E* r)``, Cerruti's
``u_x = Q / (2 pi G) ((1 - nu) / r + nu x^2 / r^3)`` and the cross terms
``u_r = -(1 - 2 nu) P / (4 pi G r)``, ``w = (1 - 2 nu) Q x / (4 pi G r^2)``: pressure pulls the
surface towards the load, a shear traction lowers the surface ahead of it).  The ratio of the
coupling to the normal compliance is ``(1 - 2 nu) / (2 (1 - nu))`` (0.0196 at nu = 0.49).

Convention: the continuous half-space kernel sampled at the grid's wave vectors (spectral, the
Stanley-Kato / Tamaas convention: the pixel values are samples of a band-limited field), the
``k = 0`` term zero.  The mean of every displacement is therefore zero: displacements, the
flat's position ``d`` and its tangential displacement ``s`` are measured from the mean plane
of the deformed surface (a periodic half-space has no finite rigid-body reference).  A single
load ``P`` in a cell ``L x L`` then has the displacement of the isolated half-space plus
``P C / (pi E* L)`` near the load (normal) and ``Q (2 - nu) C / (4 pi G L)`` (tangential),
``C = 4 zeta(1/2) beta(1/2) = -3.900265`` the square-lattice constant of ``1/r``
(:data:`LATTICE_C`).
"""

from __future__ import annotations

import math
import os
from functools import cached_property

import numpy as np
import scipy.fft as sfft
from numba import njit, prange

#: ``lim_{r->0} L (phi(r) - 1/r)`` of the mean-free periodic ``1/r`` on a square ``L x L``
#: lattice: ``4 zeta(1/2) beta(1/2)``.
LATTICE_C = -3.9002649200019
#: FFT threads (``scipy.fft`` workers); ``MMC_BEM_WORKERS`` overrides.
WORKERS = int(os.environ.get("MMC_BEM_WORKERS", "2"))


def wavevectors(ny: int, nx: int, dx: float, dy: float):
    """``(kx, ky)`` (1, nx//2+1) and (ny, 1), rad/mm, of the real FFT layout (``rfft2``)."""
    kx = 2.0 * math.pi * sfft.rfftfreq(nx, dx)[None, :]
    ky = 2.0 * math.pi * sfft.fftfreq(ny, dy)[:, None]
    return kx, ky


class Influence:
    """The half-space compliance of one grid, applied by FFT.

    Parameters
    ----------
    shape : (ny, nx)
    dx, dy : float
        Pixel sizes, mm.
    E, nu : float
        Young's modulus (MPa) and Poisson's ratio.

    Notes
    -----
    Stores the real-FFT layout coefficients (ny, nx//2+1): ``cn = 2/(E*|k|)``,
    ``cxx, cyy, cxy`` of the tangential compliance and ``cpx, cpy = (1-2nu)/(2G) k_i/|k|^2``
    of the coupling (applied times ``i``; zero on the Nyquist lines, where an odd term
    has no real counterpart).  Each ``apply`` is one forward and one inverse real FFT per
    component.
    """

    def __init__(self, shape, dx: float, dy: float, E: float, nu: float):
        ny, nx = (int(shape[0]), int(shape[1]))
        self.shape = (ny, nx)
        self.E_star = E / (1.0 - nu * nu)
        self.G = E / (2.0 * (1.0 + nu))
        self.nu = nu
        kx, ky = wavevectors(ny, nx, dx, dy)
        k2 = kx * kx + ky * ky
        k2[0, 0] = 1.0
        k = np.sqrt(k2)
        self.cn = 2.0 / (self.E_star * k)
        self.cn[0, 0] = 0.0
        g = 1.0 / (self.G * k)
        g[0, 0] = 0.0
        self.cxx = g * (1.0 - nu * kx * kx / k2)
        self.cyy = g * (1.0 - nu * ky * ky / k2)
        self.cxy = -g * nu * kx * ky / k2
        # odd in k_x and in k_y: zero on both self-conjugate Nyquist lines, where the sign of
        # the wavenumber is undefined (the operator stays symmetric under x <-> y)
        if nx % 2 == 0:
            self.cxy[:, -1] = 0.0
        if ny % 2 == 0:
            self.cxy[ny // 2, :] = 0.0
        c = (1.0 - 2.0 * nu) / (2.0 * self.G)
        self.cpx = np.broadcast_to(c * kx / k2, k2.shape).copy()
        self.cpy = np.broadcast_to(c * ky / k2, k2.shape).copy()
        self.cpx[0, 0] = self.cpy[0, 0] = 0.0
        if nx % 2 == 0:
            self.cpx[:, -1] = 0.0
            self.cpy[:, -1] = 0.0
        if ny % 2 == 0:
            self.cpx[ny // 2, :] = 0.0
            self.cpy[ny // 2, :] = 0.0
        self._c32 = None
        self._m32 = None

    def _single(self):
        """float32 copies of ``cn, cxx, cyy, cxy`` (made on first use)."""
        if self._c32 is None:
            self._c32 = tuple(a.astype(np.float32) for a in (self.cn, self.cxx, self.cyy,
                                                              self.cxy))
        return self._c32

    def _f(self, a):
        return sfft.rfft2(a, axes=(-2, -1), workers=WORKERS)

    def _b(self, a):
        return sfft.irfft2(a, s=self.shape, axes=(-2, -1), workers=WORKERS)

    def normal(self, p, single: bool = False):
        """``w = K_n p`` (ny, nx), mm, of a pressure field ``p`` (ny, nx), MPa.  ``single``:
        the transforms in single precision (relative rounding ~1e-7, half the time of
        double on a large grid); the result is float64 either way."""
        return self.normal_raw(p, single).astype(np.float64, copy=False)

    def normal_raw(self, p, single: bool = False):
        """``w = K_n p`` as :meth:`normal`, float32 with ``single``."""
        if single:
            f = self._f(p.astype(np.float32))
            _scale(f, self._single()[0])
        else:
            f = self._f(p)
            _scale(f, self.cn)
        return self._b(f)

    def tangential_stack(self, q, single: bool = False):
        """``K_t q`` (2, ny, nx) mm of the traction ``q`` (2, ny, nx) MPa: both components
        transformed together and mixed in place in Fourier space; float64, or float32 with
        ``single`` (the transforms in single precision, as in :meth:`normal`)."""
        if single:
            _, cxx, cyy, cxy = self._single()
            f = self._f(q.astype(np.float32))
        else:
            cxx, cyy, cxy = self.cxx, self.cyy, self.cxy
            f = self._f(q)
        _mix(f, cxx, cxy, cyy)
        return self._b(f)

    def tangential(self, qx, qy, single: bool = False):
        """``(u_x, u_y) = K_t q``, each (ny, nx) mm, of the traction ``q`` (MPa);
        ``single`` as in :meth:`normal`."""
        if single:
            _, cxx, cyy, cxy = self._single()
            fx, fy = self._f(qx.astype(np.float32)), self._f(qy.astype(np.float32))
            return (self._b(cxx * fx + cxy * fy).astype(np.float64),
                    self._b(cxy * fx + cyy * fy).astype(np.float64))
        fx, fy = self._f(qx), self._f(qy)
        return (self._b(self.cxx * fx + self.cxy * fy), self._b(self.cxy * fx + self.cyy * fy))

    def normal_from_shear(self, qx, qy):
        """Coupling: ``w`` (ny, nx) mm caused by the shear traction ``q``."""
        return self._b(-1j * (self.cpx * self._f(qx) + self.cpy * self._f(qy)))

    def shear_from_pressure(self, p):
        """Coupling: ``(u_x, u_y)`` (ny, nx) mm caused by the pressure ``p``."""
        fp = 1j * self._f(p)
        return self._b(self.cpx * fp), self._b(self.cpy * fp)

    @cached_property
    def _inverse(self):
        """``(mxx, mxy, myy)`` (ny, nx//2+1): the inverse of the 2 x 2 tangential symbol,
        ``[[cyy, -cxy], [-cxy, cxx]] / (cxx cyy - cxy^2)`` (``G |k| (delta_ij + nu / (1 - nu)
        k_i k_j / |k|^2)``), MPa/mm; zero at ``k = 0``."""
        det = self.cxx * self.cyy - self.cxy * self.cxy
        det[0, 0] = 1.0
        m = (self.cyy / det, -self.cxy / det, self.cxx / det)
        for a in m:
            a[0, 0] = 0.0
        return m

    def tangential_inverse(self, r, m0, single: bool = False):
        """``C^-1 r`` (2, ny, nx), MPa, of a displacement field ``r`` (2, ny, nx) mm: the
        whole grid's inverse tangential compliance (the Dirichlet-to-Neumann map of the
        half-space), with ``m0 = (m0x, m0y)`` (MPa/mm) multiplying the mean of each
        component, where the mean-free compliance has no inverse.  The preconditioner of the
        Tresca CG (:mod:`.tresca`); float64, or float32 with ``single``."""
        if single:
            if self._m32 is None:
                self._m32 = tuple(a.astype(np.float32) for a in self._inverse)
            mxx, mxy, myy = self._m32
            f = self._f(r.astype(np.float32))
        else:
            mxx, mxy, myy = self._inverse
            f = self._f(r)
        f00 = f[:, 0, 0].copy()
        _mix(f, mxx, mxy, myy)
        f[0, 0, 0], f[1, 0, 0] = m0[0] * f00[0], m0[1] * f00[1]
        return self._b(f)

    def mean_compliance(self, mask):
        """``(1_M . K_xx 1_M, 1_M . K_yy 1_M)``, mm/MPa times pixels: the compliance of a
        uniform unit traction on the pixels ``mask`` (ny, nx) bool, by Parseval from one real
        FFT of the mask (a uniform traction on the whole grid costs nothing)."""
        f = self._f(mask.astype(np.float64))
        a2 = (f.real ** 2 + f.imag ** 2) * self._half_weights[None, :]
        n = self.shape[0] * self.shape[1]
        return float(np.sum(self.cxx * a2)) / n, float(np.sum(self.cyy * a2)) / n

    @cached_property
    def _half_weights(self):
        """(nx//2+1,): how often each column of the real-FFT half spectrum counts in the full
        one (the Hermitian twins twice)."""
        w = np.full(self.cxx.shape[1], 2.0)
        w[0] = 1.0
        if self.shape[1] % 2 == 0:
            w[-1] = 1.0
        return w

    @cached_property
    def tangential_norm(self) -> float:
        """``|K_t|_2``, mm/MPa: the largest eigenvalue of the tangential symbol, ``1 / (G
        |k|)`` at the smallest nonzero wave number."""
        return float(np.max(self.cxx + self.cyy + np.sqrt((self.cxx - self.cyy) ** 2
                                                          + 4.0 * self.cxy ** 2)) / 2.0)

    @cached_property
    def tangential_diag(self) -> float:
        """The real-space self-compliance of a pixel, ``mean_k (K_xx + K_yy) / 2``, mm/MPa
        (the mean over the full spectrum of the half-spectrum coefficients, the Hermitian
        twins counted twice)."""
        s = float(np.sum((self.cxx + self.cyy) * self._half_weights[None, :])) / 2.0
        return s / (self.shape[0] * self.shape[1])

    @property
    def nbytes(self) -> int:
        """Bytes held by the coefficient arrays."""
        inv = self.__dict__.get("_inverse", ())
        return sum(a.nbytes for a in (self.cn, self.cxx, self.cyy, self.cxy, self.cpx, self.cpy)
                   + tuple(inv) + (self._c32 or ()) + (self._m32 or ()))


@njit(cache=True, nogil=True, parallel=True)
def _mix(f, cxx, cxy, cyy):
    """``f <- (cxx f_x + cxy f_y, cxy f_x + cyy f_y)`` in place; ``f`` (2, ny, nk) complex,
    the coefficients (ny, nk) real."""
    ny, nk = cxx.shape
    for i in prange(ny):
        for j in range(nk):
            fx, fy = f[0, i, j], f[1, i, j]
            f[0, i, j] = cxx[i, j] * fx + cxy[i, j] * fy
            f[1, i, j] = cxy[i, j] * fx + cyy[i, j] * fy


@njit(cache=True, nogil=True, parallel=True)
def _scale(f, c):
    """``f <- c f`` in place; ``f`` (ny, nk) complex, ``c`` (ny, nk) real."""
    ny, nk = c.shape
    for i in prange(ny):
        for j in range(nk):
            f[i, j] = c[i, j] * f[i, j]
