#!/usr/bin/env python3
"""A plain numpy/scipy/OpenCV implementation of the swivel calibration, end to end.

The baseline `bench/baseline/time_baseline.py` times `lighthouse calibrate` against: written the
way a user would write the seed paper's method (Paijens, Huang, Al-Jumaily 2021) from the
shared specs, short and straightforward, vectorised with numpy where that is the obvious way
and plain Python loops where it is not (the byte framing). It really computes the answer:

  .lhs bytes -> COBS frames -> CRC-8 check -> PULSE/STATUS (shared/spec/wire-format.md)
  -> 64-bit ticks -> sync flashes (median rise, code from the median length)
  -> running mean window period -> sweep angles from the hit centres
  -> OOTX info block -> factory-calibration correction (shared/spec/lighthouse-v1.md)
  -> theta interpolated to the phi time -> (tan theta, tan phi) per sensor and leg
  -> direct ellipse fit with Sampson-distance outlier rejection -> unit-circle centre distance
  -> radius ratios -> legs from the measured distances (scipy least_squares)
  -> sensor positions from the ratios (scipy least_squares), radius about the swivel axis
  -> optionally the validation: pose per sample by cv2.solvePnP, swivel-point spread.

Usage: swivel_baseline.py --frame frame.toml --swivel l1=swivel-l1.lhs ... [--validate] [--json OUT]
"""

import argparse
import json
import struct
import sys
import time
import tomllib
import zlib

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.optimize import least_squares

SYNC_MIN_S, SYNC_MAX_S = 50e-6, 145e-6
WINDOW_S = 1.0 / 120.0
FIELD_OF_VIEW = np.pi / 3.0
FLASH_GROUP_S = 30e-6


# ---------------------------------------------------------------- wire format

def crc8_table():
    table = []
    for b in range(256):
        c = b
        for _ in range(8):
            c = ((c << 1) ^ 0x07) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return table


CRC8 = crc8_table()


def cobs_decode(block):
    """One COBS block (no delimiter) -> payload, or None if malformed."""
    out = bytearray()
    i, n = 0, len(block)
    while i < n:
        code = block[i]
        end = i + code
        if code == 0 or end > n:
            return None
        out += block[i + 1:end]
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


def unwrap(stamps):
    """64-bit ticks from 32-bit stamps in stream order (signed 32-bit steps)."""
    s = np.asarray(stamps, dtype=np.int64)
    d = np.diff(s)
    d = (d + 2**31) % 2**32 - 2**31
    return np.concatenate([[s[0]], s[0] + np.cumsum(d)])


def pulses_with_ticks(data):
    """(channel, rise64, width) of every pulse, and the tick rate."""
    pulses, status, bad = [], [], 0
    stamps, kinds = [], []
    for block in data.split(b"\x00")[:-1]:
        if not block:
            continue
        payload = cobs_decode(block)
        if payload is None or len(payload) < 2:
            bad += 1
            continue
        body, crc = payload[:-1], payload[-1]
        c = 0
        for b in body:
            c = CRC8[c ^ b]
        if c != crc:
            bad += 1
            continue
        if body[0] == 0x01 and len(body) == 8:
            ch, rise, width = struct.unpack_from("<BIH", body, 1)
            pulses.append((ch, width))
            stamps.append(rise)
            kinds.append(1)
        elif body[0] == 0x02 and len(body) == 15:
            now, dropped, clock_hz, sensors, version = struct.unpack_from("<IIIBB", body, 1)
            status.append(clock_hz)
            stamps.append(now)
            kinds.append(2)
        else:
            bad += 1
    ticks = unwrap(stamps)
    is_pulse = np.asarray(kinds) == 1
    p = np.asarray(pulses, dtype=np.int64).reshape(-1, 2)
    clock_hz = float(status[0]) if status else 50e6
    return p[:, 0], ticks[is_pulse], p[:, 1], clock_hz, bad


# ---------------------------------------------------------------- LH1 decoding

def flashes_of(channel, rise, width, hz):
    """Sync flashes: median rise (ticks), median length (s), code index."""
    sync = (width >= SYNC_MIN_S * hz) & (width <= SYNC_MAX_S * hz)
    r, w = rise[sync], width[sync]
    order = np.argsort(r, kind="stable")
    r, w = r[order], w[order]
    starts = np.flatnonzero(np.concatenate([[True], np.diff(r) > FLASH_GROUP_S * hz]))
    ends = np.append(starts[1:], len(r))
    f_rise = np.array([np.median(r[a:b]) for a, b in zip(starts, ends)])
    f_len = np.array([np.median(w[a:b]) for a, b in zip(starts, ends)]) / hz
    code = np.clip(np.rint((f_len * 48e6 - 3000.0) / 500.0), 0, 7).astype(int)
    return f_rise, f_len, code


def ootx_info(data_bits):
    """The first complete OOTX frame of a bit stream, parsed as the LH1 info block."""
    bits = np.asarray(data_bits, dtype=np.uint8)
    zeros = 0
    i = 0
    n = len(bits)
    while i < n:
        if bits[i] == 0:
            zeros += 1
            i += 1
            continue
        if zeros < 17:
            zeros = 0
            i += 1
            continue
        # Preamble found: 16-bit words each followed by a stuffing 1.
        zeros = 0
        j = i + 1

        def word(j):
            if j + 17 > n or bits[j + 16] != 1:
                return None, j
            v = 0
            for b in bits[j:j + 16]:
                v = (v << 1) | int(b)
            return v, j + 17

        w, j = word(j)
        if w is None:
            i += 1
            continue
        length = (w >> 8) | ((w & 0xFF) << 8)  # first byte on air is the low byte
        payload = bytearray()
        ok = True
        for _ in range((length + 1) // 2 + 2):
            w, j = word(j)
            if w is None:
                ok = False
                break
            payload += bytes([w >> 8, w & 0xFF])
        if not ok:
            i += 1
            continue
        body = bytes(payload[:length])
        crc = struct.unpack_from("<I", payload, (length + 1) // 2 * 2)[0]
        if zlib.crc32(body) != crc or length < 33:
            i += 1
            continue
        v = struct.unpack_from("<HIeeeeBBeebbbeeeeBB", body)
        return {
            "id": v[1],
            "phase": [v[2], v[3]],
            "tilt": [v[4], v[5]],
            "curve": [v[8], v[9]],
            "gibphase": [v[13], v[14]],
            "gibmag": [v[15], v[16]],
        }
    return None


def fcal_correct(theta, phi, f):
    """Inverse of measured_i = a_i - phase_i - tilt_i a_j - curve_i a_j^2 - gibmag_i sin(a_i + gibphase_i)."""
    ph, ti, cu, gp, gm = (np.asarray(f[k], dtype=np.float64) for k in
                          ("phase", "tilt", "curve", "gibphase", "gibmag"))
    m = np.stack([theta, phi])
    a = m.copy()
    for _ in range(20):
        fwd = np.stack([a[i] - ph[i] - ti[i] * a[1 - i] - cu[i] * a[1 - i] ** 2
                        - gm[i] * np.sin(a[i] + gp[i]) for i in (0, 1)])
        r = fwd - m
        d = [1 - gm[i] * np.cos(a[i] + gp[i]) for i in (0, 1)]
        o = [-ti[i] - 2 * cu[i] * a[1 - i] for i in (0, 1)]
        det = d[0] * d[1] - o[0] * o[1]
        a[0] -= (d[1] * r[0] - o[0] * r[1]) / det
        a[1] -= (-o[1] * r[0] + d[0] * r[1]) / det
        if np.max(np.abs(r)) < 1e-15:
            break
    return a[0], a[1]


def decode(path):
    """Per sensor channel: arrays of (tan theta, tan phi) of its samples, plus the info block."""
    with open(path, "rb") as fh:
        data = fh.read()
    channel, rise, width, hz, bad = pulses_with_ticks(data)
    f_rise, f_len, code = flashes_of(channel, rise, width, hz)
    axis, databit, skip = code & 1, (code >> 1) & 1, (code >> 2) & 1
    info = ootx_info(databit)
    # Windows: flashes of the (single) sweeping base station.
    sweep = skip == 0
    w_rise, w_len, w_axis = f_rise[sweep], f_len[sweep], axis[sweep]
    spacing = np.diff(w_rise) / hz
    ok = np.abs(spacing / WINDOW_S - 1) < 0.01
    # Running mean of the good spacings over ~1 s (121 windows) around each window.
    good = np.where(ok, spacing, np.nan)
    filled = np.interp(np.arange(len(good)), np.flatnonzero(ok), good[ok])
    period = uniform_filter1d(filled, size=121, mode="nearest")
    period = np.append(period, period[-1])
    number = np.rint((w_rise - w_rise[0]) / hz / np.median(period)).astype(np.int64)
    # Sweep hits: the latest window opened before the rise.
    hit = width < SYNC_MIN_S * hz
    ch, r, w = channel[hit], rise[hit], width[hit]
    k = np.searchsorted(w_rise, r, side="right") - 1
    inside = k >= 0
    ch, r, w, k = ch[inside], r[inside], w[inside], k[inside]
    centre = r + w / 2.0
    dt = (centre - w_rise[k]) / hz
    angle = np.pi * dt / period[k] - np.pi / 2
    keep = (dt <= period[k]) & ((r - w_rise[k]) / hz >= w_len[k]) & (np.abs(angle) <= FIELD_OF_VIEW)
    ch, w, k, angle, t = ch[keep], w[keep], k[keep], angle[keep], centre[keep] / hz
    # Dense (window number, channel) tables; the widest pulse of a channel in a window wins.
    n_win, n_ch = number[-1] + 3, int(ch.max()) + 1
    ang = np.full((n_win, n_ch), np.nan)
    tim = np.full((n_win, n_ch), np.nan)
    ax = np.full(n_win, -1)
    ax[number] = w_axis
    order = np.argsort(w, kind="stable")
    ang[number[k[order]], ch[order]] = angle[order]
    tim[number[k[order]], ch[order]] = t[order]
    # A sample: a theta window n, the phi window n + 1; theta interpolated to the phi time from
    # theta windows n and n + 2 (as measured where n + 2 is missing).
    n = np.flatnonzero(ax[:-2] == 0)
    n = n[ax[n + 1] == 1]
    th0, th2, ph = ang[n], ang[n + 2], ang[n + 1]
    t0, t2, tp = tim[n], tim[n + 2], tim[n + 1]
    interp = th0 + (th2 - th0) * (tp - t0) / (t2 - t0)
    theta = np.where(np.isnan(interp), th0, interp)
    if info is not None:
        theta, ph = fcal_correct(theta, ph, info)
    per_channel = {}
    for c in range(n_ch):
        seen = ~np.isnan(theta[:, c]) & ~np.isnan(ph[:, c])
        per_channel[c] = np.column_stack([np.tan(theta[seen, c]), np.tan(ph[seen, c])])
    # Per sample, all sensors (for validation): rows of (tan theta, tan phi) per channel.
    samples = np.stack([np.tan(theta), np.tan(ph)], axis=-1)
    return {"points": per_channel, "samples": samples, "info": info, "bad_frames": bad,
            "pulses": len(channel)}


# ---------------------------------------------------------------- geometry

def fit_ellipse(pts):
    """Direct least-squares ellipse (Fitzgibbon) on normalised points: conic coefficients."""
    m = pts.mean(axis=0)
    s = np.sqrt(2) / np.mean(np.hypot(*(pts - m).T))
    x, y = ((pts - m) * s).T
    D = np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])
    S = D.T @ D
    # Constraint 4 a c - b^2 = 1, reduced to a 3x3 eigenproblem (Halir & Flusser).
    S1, S2, S3 = S[:3, :3], S[:3, 3:], S[3:, 3:]
    T = -np.linalg.solve(S3, S2.T)
    M = S1 + S2 @ T
    M = np.array([M[2] / 2, -M[1], M[0] / 2])
    w, v = np.linalg.eig(M)
    v = np.real(v)
    cond = 4 * v[0] * v[2] - v[1] ** 2
    a1 = v[:, np.argmax(cond > 0)]
    a = np.concatenate([a1, T @ a1])
    # Back to the original coordinates: p' = s (p - m).
    Tn = np.array([[s, 0, -s * m[0]], [0, s, -s * m[1]], [0, 0, 1]])
    Q = conic_matrix(a)
    Q = Tn.T @ Q @ Tn
    return Q / np.linalg.norm(Q)


def conic_matrix(a):
    return np.array([[a[0], a[1] / 2, a[3] / 2], [a[1] / 2, a[2], a[4] / 2], [a[3] / 2, a[4] / 2, a[5]]])


def sampson(Q, pts):
    h = np.column_stack([pts, np.ones(len(pts))])
    v = np.einsum("ij,jk,ik->i", h, Q, h)
    g = 2 * (h @ Q)[:, :2]
    return v / np.hypot(g[:, 0], g[:, 1])


def fit_robust(pts, sigmas=5.0, rounds=5):
    keep = np.ones(len(pts), bool)
    Q = fit_ellipse(pts)
    for _ in range(rounds):
        d = sampson(Q, pts)
        med = np.median(d)
        mad = np.median(np.abs(d - med))
        nxt = np.abs(d - med) <= max(sigmas * 1.4826 * mad, 1e-9)
        if np.array_equal(nxt, keep):
            break
        keep = nxt
        Q = fit_ellipse(pts[keep])
    return Q, keep


def unit_circle_distance(Q):
    """Distance from the lighthouse to the centre of the unit circle whose image is the conic."""
    q = Q / np.linalg.norm(Q)
    if np.linalg.det(q) > 0:
        q = -q
    lam, vec = np.linalg.eigh(q)
    l3, l2, l1 = lam  # ascending: l1 > l2 > 0 > l3
    s = l1 - l3
    alpha2 = max(l1 - l2, 0) / s
    beta2 = (l2 - l3) / s
    k = 1 / np.sqrt(-l1 * l3)
    return k * np.sqrt(alpha2 * l3 * l3 + beta2 * l1 * l1)


def solve_legs(design, distances):
    """Leg (x, y) from the measured distances; leg 0 pinned at its design position and the
    last leg on its design bearing from it (the paper's gauge), then a rigid 2-D fit onto the
    design positions."""
    n = len(design)
    d0 = design[:, :2]

    def unpack(x):
        p = d0.copy()
        p[1:-1] = x[:-1].reshape(-1, 2)
        u = (d0[-1] - d0[0]) / np.linalg.norm(d0[-1] - d0[0])
        p[-1] = d0[0] + x[-1] * u
        return p

    def res(x):
        p = unpack(x)
        return [np.linalg.norm(p[a] - p[b]) - L for a, b, L in distances]

    x0 = np.concatenate([d0[1:-1].ravel(), [np.linalg.norm(d0[-1] - d0[0])]])
    p = unpack(least_squares(res, x0).x)
    # Procrustes onto the design.
    mp, md = p.mean(0), d0.mean(0)
    U, _, Vt = np.linalg.svd((p - mp).T @ (d0 - md))
    R = (U @ Vt).T
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1
        R = (U @ Vt).T
    return (p - mp) @ R.T + md


def solve_sensor(legs_xy, rho, start):
    jmax = int(np.argmax(rho))

    def res(p):
        r = np.hypot(p[0] - legs_xy[:, 0], p[1] - legs_xy[:, 1])
        out = r - rho * r[jmax]
        return np.delete(out, jmax)

    return least_squares(res, start[:2]).x


def pose_spread(frame_sensors, leg_xyz, samples):
    """Validation: the swivel point of each sample's pose (cv2.solvePnP, SQPnP), and the RMS
    distance of those points from their mean (m). Samples whose reprojection RMS is more than
    ten times the median (a sensor's angle lost at the edge of a window) are left out."""
    import cv2
    K = np.eye(3)
    obj = frame_sensors.astype(np.float64)
    pts, rms = [], []
    for s in samples:
        if np.isnan(s).any():
            continue
        ok, rvec, tvec = cv2.solvePnP(obj, s.astype(np.float64), K, None, flags=cv2.SOLVEPNP_SQPNP)
        if not ok:
            continue
        R, _ = cv2.Rodrigues(rvec)
        p = obj @ R.T + tvec.ravel()
        rms.append(np.sqrt(np.mean((p[:, :2] / p[:, 2:] - s) ** 2)))
        pts.append(R @ leg_xyz + tvec.ravel())
    pts, rms = np.array(pts), np.array(rms)
    pts = pts[rms <= 10 * np.median(rms)]
    return float(np.sqrt(np.mean(np.sum((pts - pts.mean(0)) ** 2, axis=1)))), len(pts)


# ---------------------------------------------------------------- the method

def calibrate(frame, swivels, validate=False):
    sensors = frame["sensor"]
    legs = frame["leg"]
    leg_names = [l["name"] for l in legs]
    channels = [s["channel"] for s in sensors]
    design_s = np.array([s["position"] for s in sensors], dtype=float)
    design_l = np.array([l["position"] for l in legs], dtype=float)
    distances = [(leg_names.index(d["between"][0]), leg_names.index(d["between"][1]), d["length"])
                 for d in frame.get("distance", [])]
    timings = {}
    t = time.perf_counter()
    decoded = {leg: decode(path) for leg, path in swivels.items()}
    timings["decode"] = time.perf_counter() - t
    t = time.perf_counter()
    dist = np.full((len(sensors), len(legs)), np.nan)
    for leg, dec in decoded.items():
        j = leg_names.index(leg)
        for i, c in enumerate(channels):
            pts = dec["points"].get(c)
            if pts is None or len(pts) < 20:
                continue
            Q, _ = fit_robust(pts)
            dist[i, j] = unit_circle_distance(Q)
    timings["ellipses"] = time.perf_counter() - t
    t = time.perf_counter()
    legs_xy = solve_legs(design_l, distances)
    positions = design_s.copy()
    for i in range(len(sensors)):
        have = ~np.isnan(dist[i])
        rho = np.nanmin(dist[i]) / dist[i][have]
        positions[i, :2] = solve_sensor(legs_xy[have], rho, design_s[i])
    timings["solve"] = time.perf_counter() - t
    out = {
        "sensors": {str(c): positions[i].tolist() for i, c in enumerate(channels)},
        "legs": {n: [legs_xy[j, 0], legs_xy[j, 1], design_l[j, 2]] for j, n in enumerate(leg_names)},
        "unit_distances": dist.tolist(),
        "bad_frames": {leg: d["bad_frames"] for leg, d in decoded.items()},
        "base_station_id": next((d["info"]["id"] for d in decoded.values() if d["info"]), None),
    }
    if validate:
        t = time.perf_counter()
        out["validation_sigma"] = {}
        for leg, dec in decoded.items():
            j = leg_names.index(leg)
            leg_xyz = np.array([legs_xy[j, 0], legs_xy[j, 1], design_l[j, 2]])
            samples = dec["samples"][:, channels, :]
            out["validation_sigma"][leg] = pose_spread(positions, leg_xyz, samples)
        timings["validate"] = time.perf_counter() - t
    out["timings_s"] = timings
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frame", required=True)
    ap.add_argument("--swivel", action="append", required=True, metavar="LEG=FILE")
    ap.add_argument("--validate", action="store_true")
    ap.add_argument("--json")
    a = ap.parse_args()
    with open(a.frame, "rb") as fh:
        frame = tomllib.load(fh)
    swivels = dict(s.split("=", 1) for s in a.swivel)
    t = time.perf_counter()
    out = calibrate(frame, swivels, a.validate)
    out["total_s"] = time.perf_counter() - t
    text = json.dumps(out, indent=1)
    if a.json:
        with open(a.json, "w") as fh:
            fh.write(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
