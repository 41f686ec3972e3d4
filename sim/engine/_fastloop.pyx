# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The compiled executor of a :class:`sim.engine.plan.RunPlan` (see ``sim.engine.loop``).

:class:`CompiledRun` reads every rate, gain, limit, matrix, delay length, beam
constant and raw column index from the plan (by name) and does, step for step and
operation for operation, what ``sim.engine.loop.fly_python`` does, writing raw rows
into ``out``. :meth:`CompiledRun.run` runs steps ``k0 .. k1-1`` and returns one of the
codes below; :attr:`CompiledRun.done` is always the number of complete rows (also when
a call raises, e.g. on Ctrl-C).
"""

from libc.math cimport NAN, M_PI, atan2, cos, fabs, fmod, isfinite, pow, sin, sqrt

cdef double RAD2DEG = 180.0 / M_PI  # Python's math.degrees factor (and sim.engine.plan.RAD2DEG)
cdef double DEG2RAD = M_PI / 180.0  # Python's math.radians factor

cdef enum:
    LINEAR = 0
    RING = 1


cdef class Chain:
    """The executor-owned state of a chain of plan stages (linear blocks and exact delays)."""

    cdef Py_ssize_t n_stages
    cdef long[::1] kind, size, mat_off, x_off, samples, head, lo_off, lo
    cdef double[::1] fraction, mats, xs, scratch

    def __init__(self, stages):
        from sim.engine.plan import LinearStage

        import numpy as np

        n = len(stages)
        self.n_stages = n
        kind, size, mat_off, x_off, samples, fraction = [], [], [], [], [], []
        mats, xs, lows, lo_off = [], [], [], []
        m_at = x_at = lo_at = 0
        widest = 1
        for s in stages:
            if isinstance(s, LinearStage):
                order = s.order
                kind.append(LINEAR); size.append(order); samples.append(0); fraction.append(0.0)
                mat_off.append(m_at); x_off.append(x_at)
                matrix = np.asarray(s.matrix, dtype=float)
                mats.append(np.ascontiguousarray(matrix.T).ravel())
                xs.append(np.concatenate([np.asarray(s.x0, dtype=float), [0.0]]))
                lows.append(_first_rows(matrix)); lo_off.append(lo_at)
                m_at += (order + 1) * (order + 1); x_at += order + 1; lo_at += order + 1
                widest = max(widest, order + 1)
            else:
                # pilots.delays.RingDelay: the ring at head 0 holding its initial state
                kind.append(RING); size.append(s.size); samples.append(s.samples)
                fraction.append(float(s.fraction)); mat_off.append(m_at); x_off.append(x_at)
                lo_off.append(lo_at)
                xs.append(np.array(s.initial_buffer(), dtype=float)); x_at += s.size
        as_long = lambda v: np.array(v, dtype=np.int_)
        self.kind, self.size, self.mat_off = as_long(kind), as_long(size), as_long(mat_off)
        self.x_off, self.samples, self.head = as_long(x_off), as_long(samples), as_long([0] * n)
        self.lo_off = as_long(lo_off)
        self.lo = np.concatenate(lows).astype(np.int_) if lows else np.zeros(1, dtype=np.int_)
        self.fraction = np.array(fraction, dtype=float)
        self.mats = np.concatenate(mats) if mats else np.zeros(1)
        self.xs = np.concatenate(xs) if xs else np.zeros(1)
        self.scratch = np.zeros(widest)

    cdef double step(self, double u):
        cdef Py_ssize_t s, i, j, n, w, sz, h, at, i0
        cdef double acc, f, y, a0, a1, a2, a3
        cdef const long* lo
        cdef const double* c0
        cdef const double* c1
        cdef const double* c2
        cdef const double* c3
        cdef double* M
        cdef double* x
        cdef double* tmp = &self.scratch[0]
        for s in range(self.n_stages):
            if self.kind[s] == LINEAR:
                n = self.size[s]
                w = n + 1
                M = &self.mats[self.mat_off[s]]
                x = &self.xs[self.x_off[s]]
                lo = &self.lo[self.lo_off[s]]
                x[n] = u
                # M [x; u] as a sum of M's columns (stored as rows of M.T), j = 0, 1, ...: every
                # entry is summed in the Python executor's order, and the i loops vectorise;
                # columns j .. j+3 are zero above row lo[j] (a cascade's matrix is block lower
                # triangular): those zero products are not added
                acc = x[0]
                for i in range(w):
                    tmp[i] = M[i] * acc
                j = 1
                while j + 3 < w:  # four columns per pass over tmp, each entry still summed in j order
                    a0, a1, a2, a3 = x[j], x[j + 1], x[j + 2], x[j + 3]
                    c0, c1, c2, c3 = &M[j * w], &M[(j + 1) * w], &M[(j + 2) * w], &M[(j + 3) * w]
                    i0 = lo[j]
                    for i in range(i0, w):
                        tmp[i] = (((tmp[i] + c0[i] * a0) + c1[i] * a1) + c2[i] * a2) + c3[i] * a3
                    j += 4
                while j < w:
                    acc = x[j]
                    for i in range(lo[j], w):
                        tmp[i] = tmp[i] + M[j * w + i] * acc
                    j += 1
                for i in range(w):
                    x[i] = tmp[i]
                u = tmp[n]
            else:
                # pilots.delays.RingDelay.step, operation for operation (C's % can be negative)
                sz = self.size[s]
                x = &self.xs[self.x_off[s]]
                h = self.head[s]
                x[h] = u
                self.head[s] = (h + 1) % sz
                at = (h - self.samples[s]) % sz
                if at < 0:
                    at = at + sz
                y = x[at]
                f = self.fraction[s]
                if f != 0.0:
                    at = (h - self.samples[s] - 1) % sz
                    if at < 0:
                        at = at + sz
                    y = (1.0 - f) * y + f * x[at]
                u = y
        return u

    cdef void store_state(self, double[:, ::1] out, Py_ssize_t k, Py_ssize_t col, Py_ssize_t n_max):
        """The state, as the Python executor snapshots it, into ``out[k, col:col + n_max]``."""
        cdef Py_ssize_t s, i, n, sz, h, at, c = col, end = col + n_max
        cdef double* x
        for s in range(self.n_stages):
            x = &self.xs[self.x_off[s]]
            if self.kind[s] == LINEAR:
                n = self.size[s]
                for i in range(n):
                    if c >= end:
                        return
                    out[k, c] = x[i]
                    c += 1
            else:
                sz = self.size[s]
                h = self.head[s]
                for i in range(sz):  # newest first
                    if c >= end:
                        return
                    at = (h - 1 - i) % sz
                    if at < 0:
                        at = at + sz
                    out[k, c] = x[at]
                    c += 1


def _first_rows(matrix):
    """Per column j: the first row at which one of columns j .. j+3 has a nonzero entry
    (the compiled step adds four columns per pass)."""
    import numpy as np

    nonzero = np.asarray(matrix) != 0.0
    w = nonzero.shape[1]
    first = np.where(nonzero.any(axis=0), nonzero.argmax(axis=0), w)
    padded = np.concatenate([first, np.full(3, w)])
    return np.min(np.stack([padded[i : i + w] for i in range(4)]), axis=0).astype(np.int_)


def chain_run(stages, inputs):
    """Step the compiled chain ``stages`` through ``inputs`` from its initial state.

    Returns ``(outputs, states)``: the output of each step, and the state after it as the
    executor logs it (one row per step). For tests: the same chain through
    ``sim.engine.loop.chain_executor`` must give the same bits.
    """
    import numpy as np

    cdef Chain chain = Chain(stages)
    cdef Py_ssize_t k, n = len(inputs)
    cdef Py_ssize_t width = sum(s.state_size for s in stages)
    cdef double[::1] u = np.ascontiguousarray(inputs, dtype=float)
    y = np.empty(n)
    cdef double[::1] yv = y
    states = np.zeros((n, width))
    cdef double[:, ::1] sv = states
    for k in range(n):
        yv[k] = chain.step(u[k])
        chain.store_state(sv, k, 0, width)
    return y, states


def chain_step_seconds(stages, long steps):
    """Wall time (s) per step of the compiled chain ``stages`` alone, warm (``steps`` steps)."""
    import time

    cdef Chain chain = Chain(stages)
    cdef long k
    cdef double u = 0.0
    chain.step(1.0)
    start = time.perf_counter()
    for k in range(steps):
        u = chain.step(1e-3 * (k % 7) + 1e-9 * u)
    return (time.perf_counter() - start) / steps


cdef enum:
    N_MEASURED = 17  # sim.engine.plan.MEASURED: the 12 reads before the pilot, then the beams' 5


cdef class CompiledRun:
    """One run of a plan: its carried values, channels and the property accessors."""

    NEXT_CHUNK = 0  # reached k1: the caller logs the rows and calls again
    CHECK_FAILED = 1  # the envelope/ground check ended the run at row done - 1 (reason: ended)
    LAST_ROW = 2  # wrote the last row (k == steps)
    TASK_ENDED = 3  # the approach ended the run at row done - 1
    BAD_OUTPUT = 4  # a channel's output (pilot_out, channel bad_channel) is not finite: the run ends before row done

    cdef public long done, bad_channel
    cdef public double pilot_out, last_sink
    cdef public bint on_ground
    cdef public object ended
    cdef object r_theta, r_q, r_alpha, r_phi, r_psi, r_p, r_speed, r_alt, r_agl, r_hdot, r_lat, r_lon
    cdef object r_elev, r_wow, set_aileron, throttles, step_fdm, check_fn
    cdef tuple chains, write_fns
    cdef double[:, ::1] out
    cdef const double[:, ::1] tables
    cdef const double[:, ::1] remnants
    cdef long n_ch, n_writes, pitch
    cdef long[::1] ch_div, ch_meas, ch_src, ch_table, ch_rem, ch_eff, ch_own, st_col, st_n, write_ch, ch_wrap
    cdef double[::1] ch_sign, ch_dt, ch_bias, ch_ki, ch_lo, ch_hi, ch_off
    cdef double[::1] ch_cmd, ch_err, ch_out, ch_remv, ch_change, ch_int
    cdef Py_ssize_t c_remnant
    cdef bint glide, autothrottle, leveller
    cdef long steps, divisor, check_div, lev_div, n_raw, n_logged
    cdef double dt, theta_lo, theta_hi, phi_max, alpha_max, speed_lo, speed_hi
    cdef double heading, bank_limit, bank_gain, roll_gain, aileron_limit
    cdef double theta_trim, speed_trim, pilot_dt, speed_integral
    cdef double speed_ref, throttle_trim, at_kp, at_ki
    cdef double semi_major, e2, tan_gs, gs_deg, end_agl, dh, max_dev
    cdef double loc_antenna, loc_per_dot, gs_per_dot
    cdef double o0, o1, o2, r00, r01, r02, r10, r11, r12, r20, r21, r22
    cdef double throttle, dev_ft, dev_deg, loc_deg, loc_dots, gs_dots
    cdef Py_ssize_t c_loc
    cdef Py_ssize_t c_command, c_pilot, c_change, c_theta, c_q, c_elev, c_alpha, c_speed, c_alt
    cdef Py_ssize_t c_agl, c_hdot, c_phi, c_psi, c_lat, c_lon, c_throttle, c_dev_ft, c_dev_deg

    def __init__(self, plan, readers, wow, channel_writers, set_aileron, throttles, step_fdm, out, check_fn):
        from sim.engine.plan import MEASURED, PITCH_CHANNEL

        import numpy as np

        (self.r_theta, self.r_q, self.r_alpha, self.r_phi, self.r_psi, self.r_p, self.r_speed, self.r_alt,
         self.r_agl, self.r_hdot, self.r_lat, self.r_lon, self.r_elev) = [
            readers[plan.read_index(name)]
            for name in ("theta", "q", "alpha", "phi", "psi", "p", "airspeed", "altitude", "agl", "hdot",
                         "lat", "lon", "elevator_pos")
        ]
        assert MEASURED == ("theta", "q", "alpha", "phi", "psi", "p", "airspeed", "altitude", "agl", "hdot",
                            "lat", "lon", "gs_dev_ft", "gs_dev_deg", "loc_dev_deg", "loc_dots",
                            "gs_dots")  # the order of vals in run()
        self.r_wow, self.set_aileron = wow, set_aileron
        self.throttles, self.step_fdm, self.check_fn = tuple(throttles), step_fdm, check_fn
        self.out = out
        self.n_raw = len(plan.raw_columns)
        self.n_logged = out.shape[1] - self.n_raw
        (self.c_command, self.c_pilot, self.c_change, self.c_theta, self.c_q, self.c_elev, self.c_alpha,
         self.c_speed, self.c_alt, self.c_agl, self.c_hdot, self.c_phi, self.c_psi, self.c_lat, self.c_lon,
         self.c_throttle, self.c_dev_ft, self.c_dev_deg) = [
            plan.raw_index(name)
            for name in ("command", "pilot_output", "elevator_change", "theta", "q_rad", "elevator_pos",
                         "alpha", "airspeed", "altitude", "agl", "hdot", "phi", "psi", "lat", "lon",
                         "throttle", "gs_dev_ft", "gs_dev_deg")
        ]
        self.c_remnant = plan.raw_index("remnant") if plan.remnant is not None else -1
        self.c_loc = plan.raw_index("loc_dev_deg") if plan.has_localizer else -1  # then loc_dots, gs_dots
        # the channels, as arrays indexed by channel
        channels = plan.channels
        n = self.n_ch = len(channels)
        names = [ch.name for ch in channels]
        self.pitch = names.index(PITCH_CHANNEL)
        as_long = lambda v: np.array(v, dtype=np.int_)
        as_double = lambda v: np.array(v, dtype=float)
        tables = [ch.command for ch in channels if ch.command is not None]
        remnants = [ch.remnant for ch in channels if ch.remnant is not None]
        self.tables = np.ascontiguousarray(np.stack(tables) if tables else np.zeros((1, 1)), dtype=float)
        self.remnants = np.ascontiguousarray(np.stack(remnants) if remnants else np.zeros((1, 1)), dtype=float)
        table_row, rem_row, own, st_col, st_n = [], [], [], [], []
        own_at, st_at = self.n_raw - sum(len(ch.raw_columns()) for ch in channels), 0
        for ch in channels:
            table_row.append(-1 if ch.command is None else len([r for r in table_row if r >= 0]))
            rem_row.append(-1 if ch.remnant is None else len([r for r in rem_row if r >= 0]))
            width = len(ch.raw_columns())
            own.append(own_at if width else -1)
            own_at += width
            states = len(ch.state_columns())
            st_col.append(st_at); st_n.append(states)
            st_at += states
        self.ch_table, self.ch_rem, self.ch_own = as_long(table_row), as_long(rem_row), as_long(own)
        self.st_col, self.st_n = as_long(st_col), as_long(st_n)
        self.ch_div = as_long([ch.divisor for ch in channels])
        self.ch_meas = as_long([MEASURED.index(ch.measured) for ch in channels])
        self.ch_src = as_long([-1 if ch.source is None else names.index(ch.source) for ch in channels])
        self.ch_eff = as_long([ch.effector is not None for ch in channels])
        self.ch_wrap = as_long([ch.wrap for ch in channels])
        self.ch_sign = as_double([ch.sign for ch in channels])
        self.ch_dt = as_double([ch.dt for ch in channels])
        self.ch_bias = as_double([ch.bias for ch in channels])
        self.ch_ki = as_double([ch.ki for ch in channels])
        self.ch_lo = as_double([0.0 if ch.effector is None else ch.effector.change_lo for ch in channels])
        self.ch_hi = as_double([0.0 if ch.effector is None else ch.effector.change_hi for ch in channels])
        self.ch_off = as_double([0.0 if ch.effector is None else ch.effector.offset for ch in channels])
        self.ch_cmd, self.ch_err, self.ch_out = np.zeros(n), np.zeros(n), np.zeros(n)
        self.ch_remv, self.ch_change, self.ch_int = np.zeros(n), np.zeros(n), np.zeros(n)
        self.chains = tuple(Chain(ch.chain) for ch in channels)
        fns, which = [], []
        for i, writers in enumerate(channel_writers):
            for w in writers:
                fns.append(w); which.append(i)
        self.write_fns, self.write_ch, self.n_writes = tuple(fns), as_long(which or [0]), len(fns)
        sched, lim, lev, trim = plan.schedule, plan.limits, plan.leveller, plan.trim
        self.steps, self.divisor = sched.steps, sched.pilot_divisor
        self.check_div, self.lev_div = sched.check_divisor, sched.leveller_divisor
        self.dt, self.pilot_dt = plan.dt, plan.pilot_dt
        self.theta_lo, self.theta_hi, self.phi_max = lim.theta_lo, lim.theta_hi, lim.phi_max
        self.alpha_max, self.speed_lo, self.speed_hi = lim.alpha_max, lim.speed_lo, lim.speed_hi
        self.leveller, self.heading, self.bank_limit = lev.enabled, lev.heading_deg, lev.bank_limit_deg
        self.bank_gain, self.roll_gain, self.aileron_limit = lev.bank_gain, lev.roll_rate_gain, lev.aileron_limit
        self.theta_trim, self.speed_trim, self.throttle = trim.theta, trim.speed, trim.throttle
        approach, at = plan.approach, plan.autothrottle
        self.glide = approach is not None
        self.autothrottle = at is not None and at.enabled
        if at is not None:
            self.at_kp, self.at_ki = at.kp, at.ki
            self.speed_ref, self.throttle_trim = at.speed_ref, at.throttle_trim
        if approach is not None:
            beam = approach.beam
            self.semi_major, self.e2 = beam.semi_major_ft, beam.e2
            self.tan_gs, self.gs_deg = beam.tan_gs, beam.glide_slope_deg
            self.o0, self.o1, self.o2 = [float(v) for v in beam.origin]
            r = beam.rotation
            self.r00, self.r01, self.r02 = float(r[0, 0]), float(r[0, 1]), float(r[0, 2])
            self.r10, self.r11, self.r12 = float(r[1, 0]), float(r[1, 1]), float(r[1, 2])
            self.r20, self.r21, self.r22 = float(r[2, 0]), float(r[2, 1]), float(r[2, 2])
            self.loc_antenna, self.loc_per_dot = beam.loc_antenna_ft, beam.loc_deg_per_dot
            self.gs_per_dot = beam.gs_deg_per_dot
            self.end_agl, self.dh = approach.end_agl_ft, approach.decision_height_ft
            self.max_dev = approach.max_dev_below_dh_ft
        self.speed_integral = 0.0
        self.pilot_out = self.last_sink = 0.0
        self.dev_ft = self.dev_deg = self.loc_deg = self.loc_dots = self.gs_dots = NAN
        self.done = 0
        self.bad_channel = -1
        self.ended = None

    cdef void beam(self, double lat_deg, double lon_deg, double h):
        """sim.engine.plan.BeamGeometry.measure, operation for operation."""
        cdef double lat = lat_deg * DEG2RAD, lon = lon_deg * DEG2RAD
        cdef double sin_lat = sin(lat), cos_lat = cos(lat)
        cdef double n = self.semi_major / sqrt(1.0 - self.e2 * pow(sin_lat, 2.0))
        cdef double dx = (n + h) * cos_lat * cos(lon) - self.o0
        cdef double dy = (n + h) * cos_lat * sin(lon) - self.o1
        cdef double dz = (n * (1.0 - self.e2) + h) * sin_lat - self.o2
        cdef double along = self.r00 * dx + self.r01 * dy + self.r02 * dz
        cdef double cross = self.r10 * dx + self.r11 * dy + self.r12 * dz
        cdef double up = self.r20 * dx + self.r21 * dy + self.r22 * dz
        cdef double dist = -along
        self.dev_deg = atan2(up, dist) * RAD2DEG - self.gs_deg
        self.loc_deg = atan2(cross, self.loc_antenna - along) * RAD2DEG
        self.dev_ft = up - dist * self.tan_gs
        self.loc_dots = self.loc_deg / self.loc_per_dot
        self.gs_dots = self.dev_deg / self.gs_per_dot

    def run(self, long k0, long k1):
        """Run steps ``k0 .. k1 - 1``; return a code (NEXT_CHUNK, CHECK_FAILED, ...)."""
        cdef long k, i, c, div
        cdef double theta, q, alpha, phi, psi, p, airspeed, alt, agl, hdot, lat, lon, elev
        cdef double u, y, e, cmd, err, heading_error, phi_cmd, aileron, value
        cdef double vals[N_MEASURED]
        cdef bint on_ground, bad, task_end
        cdef double[:, ::1] out = self.out
        cdef Py_ssize_t pc = self.pitch
        for k in range(k0, k1):
            self.done = k
            theta = self.r_theta(); q = self.r_q(); alpha = self.r_alpha(); phi = self.r_phi()
            psi = self.r_psi(); p = self.r_p(); airspeed = self.r_speed(); alt = self.r_alt()
            agl = self.r_agl(); hdot = self.r_hdot(); lat = self.r_lat(); lon = self.r_lon()
            bad = task_end = False
            if self.glide:
                self.beam(lat, lon, alt)
            if self.check_div == 1 or k % self.check_div == 0:
                on_ground = self.r_wow() > 0.0
                if on_ground or not (
                    self.theta_lo <= theta <= self.theta_hi and -self.phi_max <= phi <= self.phi_max
                    and -self.alpha_max <= alpha <= self.alpha_max
                    and self.speed_lo <= airspeed <= self.speed_hi
                    and agl > 0.0 and isfinite(q) and isfinite(alt)
                ):
                    self.on_ground = on_ground
                    self.ended = self.check_fn(k, theta, q, alpha, phi, psi, p, airspeed, alt, agl, hdot,
                                               lat, lon, on_ground, self.last_sink)
                    bad = self.ended is not None
                if not bad:
                    self.last_sink = -hdot
            if self.glide and not bad:
                task_end = agl <= self.end_agl or (agl < self.dh and fabs(self.dev_ft) > self.max_dev)
            if not (bad or task_end):
                vals[0] = theta; vals[1] = q; vals[2] = alpha; vals[3] = phi; vals[4] = psi; vals[5] = p
                vals[6] = airspeed; vals[7] = alt; vals[8] = agl; vals[9] = hdot; vals[10] = lat
                vals[11] = lon; vals[12] = self.dev_ft; vals[13] = self.dev_deg; vals[14] = self.loc_deg
                vals[15] = self.loc_dots; vals[16] = self.gs_dots
                for c in range(self.n_ch):  # sim.engine.loop.fly_python's channel loop, operation for operation
                    div = self.ch_div[c]
                    if div != 1 and k % div != 0:
                        continue
                    if self.ch_table[c] >= 0:
                        cmd = self.tables[self.ch_table[c], k]
                    else:
                        cmd = self.ch_out[self.ch_src[c]]
                    self.ch_cmd[c] = cmd
                    e = cmd - vals[self.ch_meas[c]]
                    if self.ch_wrap[c]:  # Python's floored (e + 180) % 360 - 180
                        e = fmod(e + 180.0, 360.0)
                        if e < 0.0:
                            e = e + 360.0
                        e = e - 180.0
                    self.ch_err[c] = e
                    y = (<Chain>self.chains[c]).step(e)
                    if not isfinite(y):
                        self.pilot_out = y
                        self.bad_channel = c
                        return self.BAD_OUTPUT
                    if self.ch_rem[c] >= 0:  # after the delay, before sign and clip
                        self.ch_remv[c] = self.remnants[self.ch_rem[c], k // div]
                        y = y + self.ch_remv[c]
                    if self.ch_eff[c]:
                        u = self.ch_sign[c] * y
                        self.ch_change[c] = self.ch_hi[c] if u > self.ch_hi[c] else (
                            self.ch_lo[c] if u < self.ch_lo[c] else u)
                        self.ch_out[c] = y
                    else:
                        self.ch_int[c] = self.ch_int[c] + e * self.ch_dt[c]
                        y = (self.ch_bias[c] + self.ch_sign[c] * y) + self.ch_sign[c] * (self.ch_ki[c] * self.ch_int[c])
                        self.ch_out[c] = y
                        self.ch_change[c] = y
                if self.autothrottle and (self.divisor == 1 or k % self.divisor == 0):
                    err = self.speed_ref - airspeed
                    self.speed_integral = self.speed_integral + err * self.pilot_dt
                    cmd = self.throttle_trim + self.at_kp * err + self.at_ki * self.speed_integral
                    self.throttle = 1.0 if cmd > 1.0 else (0.0 if cmd < 0.0 else cmd)
                    for w in self.throttles:
                        w(self.throttle)
            elev = self.r_elev()
            out[k, self.c_command] = self.ch_cmd[pc]; out[k, self.c_pilot] = self.ch_out[pc]
            out[k, self.c_change] = self.ch_change[pc]; out[k, self.c_theta] = theta; out[k, self.c_q] = q
            out[k, self.c_elev] = elev; out[k, self.c_alpha] = alpha; out[k, self.c_speed] = airspeed
            out[k, self.c_alt] = alt; out[k, self.c_agl] = agl; out[k, self.c_hdot] = hdot
            out[k, self.c_phi] = phi; out[k, self.c_psi] = psi; out[k, self.c_lat] = lat
            out[k, self.c_lon] = lon; out[k, self.c_throttle] = self.throttle
            out[k, self.c_dev_ft] = self.dev_ft; out[k, self.c_dev_deg] = self.dev_deg
            if self.c_remnant >= 0:
                out[k, self.c_remnant] = self.ch_remv[pc]
            if self.c_loc >= 0:
                out[k, self.c_loc] = self.loc_deg; out[k, self.c_loc + 1] = self.loc_dots
                out[k, self.c_loc + 2] = self.gs_dots
            for c in range(self.n_ch):
                i = self.ch_own[c]
                if i >= 0:
                    out[k, i] = self.ch_cmd[c]; out[k, i + 1] = self.ch_err[c]
                    out[k, i + 2] = self.ch_out[c]; out[k, i + 3] = self.ch_change[c]
                    if self.ch_rem[c] >= 0:
                        out[k, i + 4] = self.ch_remv[c]
                if self.n_logged and self.st_n[c]:
                    (<Chain>self.chains[c]).store_state(out, k, self.n_raw + self.st_col[c], self.st_n[c])
            self.done = k + 1
            if bad:
                return self.CHECK_FAILED
            if task_end:
                return self.TASK_ENDED
            if k == self.steps:
                return self.LAST_ROW
            for i in range(self.n_writes):  # a change about trim (the elevator's trim is the FCS's)
                c = self.write_ch[i]
                value = self.ch_change[c] if self.ch_off[c] == 0.0 else self.ch_off[c] + self.ch_change[c]
                self.write_fns[i](value)
            if self.leveller and k % self.lev_div == 0:
                heading_error = fmod(self.heading - psi + 180.0, 360.0)  # Python's floored % 360
                if heading_error < 0.0:
                    heading_error = heading_error + 360.0
                heading_error = heading_error - 180.0
                phi_cmd = (self.bank_limit if heading_error > self.bank_limit
                           else (-self.bank_limit if heading_error < -self.bank_limit else heading_error))
                aileron = self.bank_gain * (phi_cmd - phi) - self.roll_gain * RAD2DEG * p
                self.set_aileron(self.aileron_limit if aileron > self.aileron_limit
                                 else (-self.aileron_limit if aileron < -self.aileron_limit else aileron))
            self.step_fdm()
        return self.NEXT_CHUNK
