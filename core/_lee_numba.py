"""The compiled kernel of :mod:`towerskel.core.lee_sparse` (numba; imported only when numba is installed)."""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def neighbourhood(img, k, steps, nb):
    for i in range(27):
        nb[i] = img[k + steps[i]]


@numba.njit(cache=True, nogil=True)
def deletable(nb, lut, octants, adjmask, simple_only):
    if not simple_only:
        s = 0
        for i in range(27):
            s += nb[i]
        if s == 2:  # an end point: one neighbour besides the centre
            return False
        euler = 0
        for o in range(8):
            n = 1
            for j in range(7):
                if nb[octants[o, j]] == 1:
                    n |= 1 << (7 - j)
            euler += lut[n]
        if euler != 0:
            return False
    # simple: the foreground neighbours form at most one 26-connected component -- grown from the
    # lowest one as a bit mask (bit i: neighbourhood position i) until it stops growing
    fg = 0
    for i in range(27):
        if i != 13 and nb[i] == 1:
            fg |= 1 << i
    if fg == 0:
        return True
    comp = fg & -fg
    while True:
        grown = comp
        for i in range(27):
            if (comp >> i) & 1:
                grown |= adjmask[i]
        grown &= fg
        if grown == comp:
            break
        comp = grown
    return comp == fg


@numba.njit(cache=True, nogil=True)
def kernel(img, keys, steps, border, n_borders, lut, octants, adjmask, recheck_simple_only):
    nb = np.zeros(27, dtype=np.uint8)
    cand = np.empty(len(keys), dtype=np.int64)
    n = len(keys)
    unchanged = 0
    while unchanged < n_borders:
        unchanged = 0
        for j in range(n_borders):
            off = border[j]
            m = 0
            for q in range(n):  # the candidates, on the volume as it stands
                k = keys[q]
                if img[k + off] != 0:
                    continue
                neighbourhood(img, k, steps, nb)
                if deletable(nb, lut, octants, adjmask, False):
                    cand[m] = k
                    m += 1
            gone = 0
            for q in range(m):  # re-checked one by one, in scan order, on the volume as it changes
                k = cand[q]
                neighbourhood(img, k, steps, nb)
                if deletable(nb, lut, octants, adjmask, recheck_simple_only):
                    img[k] = 0
                    gone += 1
            if gone == 0:
                unchanged += 1
            else:
                w = 0
                for q in range(n):
                    k = keys[q]
                    if img[k] != 0:
                        keys[w] = k
                        w += 1
                n = w
    return keys[:n].copy()
