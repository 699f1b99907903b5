"""The estimator's force: `force_source` (tunable Enumeration, command = 0 the default, input = 1)
and the Real input `u_applied` (the force that acted over the last step), in both FMI versions.

With force_source = input the regressor of the update at a communication point takes the
u_applied set at that point instead of the FMU's own last u; a non-finite u_applied is accepted
by the setter (every other Real input rejects it), the update then takes the command, and that
doStep returns a Warning once. The estimates are compared with reference.Estimator (written from
the paper, not from the Rust code) fed the same samples and the same force, at every step.

The plants' output u_applied (the force held over the last completed step) is checked in both
versions and connected to PrnnAbc's input, directly and through an actuator.

The replay tests record a closed loop that the FMU did not produce (the RK4 cart-pole of
reference.py driven by a NumPy backstepping law with a sine reference) and replay it open loop
into a fresh adaptive FMU with a 1.5 times wrong model: with the measured force its estimates
are the reference's and land on the plant's true theta; with its own command they do not. The
same log as a CSV (time, x1, x2, x2_dot, u_applied, force_source) is replayed by fmpy
(simulate_fmu with the CSV as input) and by fmusim (--input-file). Both apply the tunable
Enumeration from the file, at every communication point before the step and in Initialization
Mode: fmpy's Input takes every variable that is an input or tunable (an Enumeration through
fmi2SetInteger / fmi3SetInt64, the row at t after an event), fmusim's FMIApplyInput every
variable of the file, discrete and tunable ones as the row at t (an FMI 2.0 Enumeration as
Integer, FMI 3.0 as Int64). fmusim is not part of the Python environment: the test looks for
$FMUSIM, then fmusim on the PATH, then target/fmusim/fmusim, and skips without it. (fmusim also
ends its run, exit code 1, at a doStep that returns Warning, so a CSV with a non-finite
u_applied under force_source = input stops it there; fmpy carries on.)"""

import ctypes
import math
import os
import pathlib
import shutil
import struct
import subprocess
import tempfile
import zlib

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave, fmi2True
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64
from fmpy.fmi1 import FMICallException
from fmpy.util import read_csv

import reference as ref
from conftest import FMU_PATH
from fmi3_support import *  # noqa: F401,F403  (the fixtures)
from fmi3_support import FMU3_PATH

ROOT = pathlib.Path(__file__).resolve().parents[2]
OK, WARNING, ERROR = 0, 1, 3
H = 1e-3
# The plant: the FMU's default model. The adaptive instances: m_c, m and l 1.5 times that (theta1
# is the same, theta2 = 1/l and theta3 = 1/(l (m_c + m)) are 2/3 and 0.44 times the truth).
TRUE = dict(m_c=1.0, m=0.1, l=0.5)
MODEL = dict(m_c=1.5, m=0.15, l=0.75)
INPUTS = ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot", "u_applied"]
EST = ["theta1_hat", "theta2_hat", "theta3_hat", "d_hat"]
OUT = ["u", "u_prnn", "u_qp", "phi", "S1", "S2", "V"] + EST
# The FMU against the reference: 1e-9 of the estimates' scale (theta and d are of order 1; d_hat
# passes through zero, where a relative bound alone would ask for more than the last bits). The
# informed filter is ill-conditioned early and after a switch of force_source: measured, the two
# drift apart by up to 3.5e-10 in d_hat over 2 s of the switching run, 1.5e-11 without switches.
TOL = dict(rtol=1e-9, atol=1e-9)


# --- both FMI versions behind one interface -----------------------------------------------------

class Fmi2:
    version = "fmi2"

    def __init__(self, logged, vr):
        self.logged, self.s, self.vr = logged, logged.slave, vr

    def init(self, reals=None, ints=None):
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        if ints:
            self.set_int(list(ints), list(ints.values()))
        if reals:
            self.set(list(reals), list(reals.values()))
        self.s.exitInitializationMode()

    def refs(self, names):
        return [self.vr[n] for n in names]

    def set(self, names, values):
        self.s.setReal(self.refs(names), list(values))

    def get(self, names):
        return self.s.getReal(self.refs(names))

    def set_int(self, names, values):
        self.s.setInteger(self.refs(names), list(values))

    def get_int(self, names):
        return self.s.getInteger(self.refs(names))

    def set_status(self, names, values):
        """fmi2SetReal's status, from the library itself (fmpy's wrapper raises on Error)."""
        n = len(names)
        return self.s.dll.fmi2SetReal(self.s.component, (ctypes.c_uint * n)(*self.refs(names)), n,
                                  (ctypes.c_double * n)(*values))

    def step(self, t, h):
        """fmi2DoStep's status (OK or Warning; fmpy raises on anything worse)."""
        return self.s.fmi2DoStep(self.s.component, t, h, fmi2True)

    def get_state(self):
        return self.s.getFMUstate()

    def set_state(self, state):
        self.s.setFMUstate(state)

    def serialize(self, state):
        return bytes(self.s.serializeFMUstate(state))

    def deserialize(self, blob):
        return self.s.deSerializeFMUstate(blob)


class Fmi3(Fmi2):
    version = "fmi3"

    def init(self, reals=None, ints=None):
        self.s.enterInitializationMode(startTime=0.0)
        if ints:
            self.set_int(list(ints), list(ints.values()))
        if reals:
            self.set(list(reals), list(reals.values()))
        self.s.exitInitializationMode()

    def set(self, names, values):
        self.s.setFloat64(self.refs(names), list(values))

    def get(self, names):
        return self.s.getFloat64(self.refs(names))

    def set_int(self, names, values):
        self.s.setInt64(self.refs(names), list(values))

    def get_int(self, names):
        return self.s.getInt64(self.refs(names))

    def set_status(self, names, values):
        n = len(names)
        return self.s.dll.fmi3SetFloat64(self.s.component, (ctypes.c_uint * n)(*self.refs(names)),
                                     n, (fmi3Float64 * n)(*values), n)

    def step(self, t, h):
        flags = [fmi3Boolean(), fmi3Boolean(), fmi3Boolean()]
        last = fmi3Float64()
        status = self.s.fmi3DoStep(self.s.component, t, h, fmi3Boolean(True),
                                   *[ctypes.byref(f) for f in flags], ctypes.byref(last))
        assert [f.value for f in flags] == [False, False, False] and last.value == t + h
        return status

    def get_state(self):
        return self.s.getFMUState()

    def set_state(self, state):
        self.s.setFMUState(state)

    def serialize(self, state):
        return bytes(self.s.serializeFMUState(state))

    def deserialize(self, blob):
        return self.s.deserializeFMUState(blob)


@pytest.fixture(params=["fmi2", "fmi3"])
def make(request):
    """make(logging_on=False) -> a fresh instance of the FMI version of the parameter."""
    if request.param == "fmi2":
        make_slave, vr = request.getfixturevalue("make_slave"), request.getfixturevalue("vr")
        return lambda logging_on=False: Fmi2(make_slave(logging_on=logging_on), vr)
    make_slave3, vr3 = request.getfixturevalue("make_slave3"), request.getfixturevalue("vr3")
    return lambda logging_on=False: Fmi3(make_slave3(logging_on=logging_on), vr3)


# --- closed loops with the Python plant --------------------------------------------------------

def sine(t, parts=((0.12, 0.7), (0.05, 2.3))):
    """x1d, x1d_dot, x1d_ddot of a sum of sines (amplitude in rad, frequency in Hz)."""
    out = np.zeros(3)
    for a, f in parts:
        w = 2 * math.pi * f
        out += [a * math.sin(w * t), a * w * math.cos(w * t), -a * w * w * math.sin(w * t)]
    return list(out)


def disturbance(t):
    return 0.1 * math.sin(2 * t) + (0.4 if t >= 0.8 else 0.0)


def closed_loop(fmu, steps, *, mode=None, source=0, ints=None, actuator=lambda u: u,
                measure=lambda k, force: force, force_source=lambda k: 0, est=None):
    """The FMU (model MODEL) tracks a sine on the RK4 plant (TRUE) from 0.2 rad. The plant is
    driven by actuator(u) of the FMU's u; u_applied at step k is measure(k, force held over the
    last step); force_source(k) is set before step k when it changes. When `est` is given its
    estimates are compared with the FMU's at every step (before the step's sample) and it is fed
    the same sample. Returns the outputs OUT per step and the doStep statuses."""
    ints = dict(ints or {}, acceleration_source=source)
    if mode is not None:
        ints["rls_mode"] = mode
    current = force_source(0)
    ints["force_source"] = current
    fmu.init(reals=dict(MODEL, x1=0.2, u_min=-8.0, u_max=8.0), ints=ints)
    state = np.array([0.2, 0.0, 0.0, 0.0])
    force = 0.0  # held over the last step
    outputs, statuses = [], []
    for k in range(steps):
        t = k * H
        d = disturbance(t)
        x2_dot = ref.pole_derivative(state, force, d)[1]
        u_applied = measure(k, force)
        fs = force_source(k)
        if fs != current:
            fmu.set_int(["force_source"], [fs])
            current = fs
        fmu.set(INPUTS, [state[0], state[1], x2_dot, *sine(t), u_applied])
        out = fmu.get(OUT)
        outputs.append(out)
        if est is not None:
            np.testing.assert_allclose(out[-4:], est.z, **TOL, err_msg=f"{fmu.version}, t = {t}")
            est.sample(state[0], state[1], x2_dot, out[0], H, measured=source == 1,
                       u_applied=u_applied, force_source=fs)
        force = actuator(out[0])
        state = ref.rk4(state, force, d, H)
        statuses.append(fmu.step(t, H))
    return np.array(outputs), statuses


def estimator(mode=None):
    return ref.Estimator(ref.DEFAULT_RLS_MODE if mode is None else mode, ref.theta_of(**MODEL))


@pytest.mark.parametrize("mode, source", [(None, 0), (None, 1), (3, 0), (1, 1)])
def test_input_with_the_fmus_own_last_u_is_bit_identical_to_command(make, mode, source):
    """The regressor's force is the same number either way, so every output is the same bits."""
    command, _ = closed_loop(make(), 1500, mode=mode, source=source)
    given, statuses = closed_loop(make(), 1500, mode=mode, source=source,
                                  force_source=lambda k: 1)
    assert np.array_equal(command, given)
    assert set(statuses) == {OK}
    # Not vacuous: the estimates moved and the force was not constant.
    assert np.ptp(command[:, OUT.index("theta3_hat")]) > 1e-2
    assert np.ptp(command[:, 0]) > 1.0


def actuator(u):
    """An actuator with 20 % too little gain and an offset: the force that reaches the cart."""
    return 0.8 * u + 0.3


@pytest.mark.parametrize("mode, source", [(None, 0), (None, 1), (3, 0), (2, 1)])
def test_input_with_another_force_follows_the_reference_fed_that_force(make, mode, source):
    """The plant gets actuator(u), and u_applied says so: the estimates are the reference's fed
    the measured force (at 1e-9 at every step), and differ from the command run's, which
    attributes the actuator's error to the model."""
    given, statuses = closed_loop(make(), 2000, mode=mode, source=source, actuator=actuator,
                                  force_source=lambda k: 1, est=estimator(mode))
    assert set(statuses) == {OK}
    command, _ = closed_loop(make(), 2000, mode=mode, source=source, actuator=actuator,
                             est=estimator(mode))
    theta3 = OUT.index("theta3_hat")
    assert np.max(np.abs(given[:, theta3] - command[:, theta3])) > 0.05


def test_force_source_switches_between_steps_and_the_reference_follows(make):
    """force_source is tunable: input from 0.3 s to 0.9 s and from 1.4 s on, command otherwise,
    with the actuator of the previous test; the reference switches at the same samples."""
    def switching(k):
        return int(300 <= k < 900 or k >= 1400)

    outputs, statuses = closed_loop(make(), 2000, actuator=actuator, force_source=switching,
                                    est=estimator())
    assert set(statuses) == {OK}
    always_command, _ = closed_loop(make(), 2000, actuator=actuator)
    # Identical up to the first switch (the update at sample 300 is the first to differ; it shows
    # in the outputs of sample 301), different after it.
    assert np.array_equal(outputs[:301], always_command[:301])
    assert not np.array_equal(outputs[301], always_command[301])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_u_applied_with_input_takes_the_command_and_warns_once(make, bad):
    """The setter accepts it (OK); the first doStep whose update meets it returns Warning and,
    with logging on, logs a message in logStatusWarning naming u_applied; later ones are OK and
    silent; each such update takes the command, as the reference does."""
    nan_at = {5, 6, 40, 41, 42, 700}

    def measure(k, force):
        return bad if k in nan_at else force

    for logging_on in (True, False):
        fmu = make(logging_on=logging_on)
        est = estimator()
        _, statuses = closed_loop(fmu, 1000, actuator=actuator, measure=measure,
                                  force_source=lambda k: 1, est=est)
        assert [k for k, s in enumerate(statuses) if s != OK] == [5]
        assert statuses[5] == WARNING
        assert est.substituted == len(nan_at)
        warnings = [(s, c, m) for s, c, m in fmu.logged.messages if s == WARNING]
        if logging_on:
            assert len(warnings) == 1, warnings
            status, category, message = warnings[0]
            assert category == "logStatusWarning"
            assert "u_applied" in message
        else:
            assert warnings == []


def test_the_setter_returns_ok_for_a_non_finite_u_applied_only(make):
    fmu = make()
    fmu.init(reals=dict(x1=0.1))
    for bad in (math.nan, math.inf, -math.inf):
        assert fmu.set_status(["u_applied"], [bad]) == OK
        assert fmu.set_status(["x1", "u_applied"], [0.2, bad]) == OK
        value = fmu.get(["u_applied"])[0]
        assert math.isnan(value) if math.isnan(bad) else value == bad
        # Every other input still refuses it, by name.
        with pytest.raises(FMICallException) as info:
            fmu.set(["x2_dot"], [bad])
        assert info.value.status == ERROR
        assert "x2_dot" in fmu.logged.errors()[-1]
    assert fmu.step(0.0, H) == OK


@pytest.mark.parametrize("md_fixture", ["md", "md3"])
def test_u_applied_is_the_only_real_input_that_takes_non_finite_values(md_fixture, request):
    """Every Real input of the model description but u_applied refuses NaN and the infinities
    by name (and keeps its value); u_applied takes them."""
    md = request.getfixturevalue(md_fixture)
    fmu = (Fmi2 if md_fixture == "md" else Fmi3)(
        request.getfixturevalue("make_slave" if md_fixture == "md" else "make_slave3")(),
        request.getfixturevalue("vr" if md_fixture == "md" else "vr3"))
    fmu.init(reals=dict(x1=0.1))
    inputs = [v.name for v in md.modelVariables
              if v.causality == "input" and v.type in ("Real", "Float64")]
    assert inputs == ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot", "u_applied"]
    for name in inputs:
        for bad in (math.nan, math.inf, -math.inf):
            before = fmu.get([name])
            if name == "u_applied":
                assert fmu.set_status([name], [bad]) == OK
                continue
            assert fmu.set_status([name], [bad]) == ERROR
            assert name in fmu.logged.errors()[-1] and "finite" in fmu.logged.errors()[-1]
            assert fmu.get([name]) == before


def test_non_finite_u_applied_with_command_changes_nothing_and_warns_never(make):
    plain, statuses = closed_loop(make(logging_on=True), 1000, actuator=actuator)
    fmu = make(logging_on=True)
    noisy, noisy_statuses = closed_loop(
        fmu, 1000, actuator=actuator,
        measure=lambda k, force: [math.nan, math.inf, -math.inf][k % 3] if k % 7 else force)
    assert np.array_equal(plain, noisy)
    assert set(statuses) == set(noisy_statuses) == {OK}
    assert not [m for s, _, m in fmu.logged.messages if s == WARNING]


def test_force_source_is_a_tunable_enumeration_and_rejects_other_items(make):
    fmu = make()
    fmu.init(reals=dict(x1=0.1))
    assert fmu.get_int(["force_source"]) == [0]  # the default: command
    assert fmu.step(0.0, H) == OK
    # In Step Mode: set, read back, used by the next step.
    fmu.set_int(["force_source"], [1])
    assert fmu.get_int(["force_source"]) == [1]
    for bad in (2, -1):
        with pytest.raises(FMICallException) as info:
            fmu.set_int(["force_source"], [bad])
        assert info.value.status == ERROR
        assert "force_source" in fmu.logged.errors()[-1]
        assert fmu.get_int(["force_source"]) == [1]
    assert fmu.step(H, H) == OK
    fmu.set_int(["force_source"], [0])
    assert fmu.get_int(["force_source"]) == [0]
    assert fmu.step(2 * H, H) == OK


@pytest.mark.parametrize("md_fixture", ["md", "md3"])
def test_the_model_description_declares_force_source_and_u_applied(md_fixture, request):
    md = request.getfixturevalue(md_fixture)
    by_name = {v.name: v for v in md.modelVariables}
    fs, ua = by_name["force_source"], by_name["u_applied"]
    assert (fs.valueReference, fs.type, fs.causality, fs.variability) == (
        50, "Enumeration", "parameter", "tunable")
    assert int(fs.start) == 0
    items = {t.name: t for t in md.typeDefinitions}[fs.declaredType.name].items
    assert [(i.name, int(i.value)) for i in items] == [("command", 0), ("input", 1)]
    assert (ua.valueReference, ua.causality, ua.variability) == (51, "input", "continuous")
    assert ua.type in ("Real", "Float64") and float(ua.start) == 0.0
    unit = ua.unit or (ua.declaredType.unit if ua.declaredType else None)
    assert unit == "N"


def test_fmi2_and_fmi3_agree_bit_for_bit_with_a_measured_force(make_slave, vr, make_slave3,
                                                                vr3):
    """The same closed loop with force_source = input, the actuator's force and a few non-finite
    measurements: the same outputs to the bit and the same statuses in both versions."""
    def measure(k, force):
        return math.nan if k in (50, 51, 900) else force

    runs = [closed_loop(fmu, 1200, actuator=actuator, measure=measure, force_source=lambda k: 1)
            for fmu in (Fmi2(make_slave(), vr), Fmi3(make_slave3(), vr3))]
    (two, s2), (three, s3) = runs
    assert np.array_equal(two, three)
    assert s2 == s3 and s2[50] == WARNING


def payload_offset(blob):
    """Where the model's bytes start in a serialized state: magic (8) | envelope version u32 |
    FMI version u8 | token length u32 | token | life-cycle state u32 | start f64 | stop defined
    u8 | stop f64 | time f64 | model length u32."""
    (token_len,) = struct.unpack_from("<I", blob, 13)
    return 17 + token_len + 4 + 8 + 1 + 8 + 8 + 4


def with_layout_version(blob, version):
    """The blob with the model's layout version replaced and the CRC-32 recomputed."""
    b = bytearray(blob[:-4])
    struct.pack_into("<I", b, payload_offset(blob), version)
    return bytes(b) + struct.pack("<I", zlib.crc32(bytes(b)))


def test_states_keep_u_applied_and_the_warn_once_and_old_layouts_are_refused(make):
    """A state holds u_applied (a NaN too) and the count of substituted forces: restored after
    the warning, a later NaN stays silent; restored from before it, the NaN warns again. A blob
    whose model part says layout 3 (the FMUs before force_source) is refused naming the
    version; the same blob with the current layout comes back."""
    fmu = make(logging_on=True)
    fmu.init(reals=dict(MODEL, x1=0.1), ints=dict(force_source=1))
    x = 0.1
    for k in range(3):
        fmu.set(["x1", "u_applied"], [x, 0.5])
        assert fmu.step(k * H, H) == OK
        x += 1e-4
    before = fmu.get_state()
    fmu.set(["x1", "u_applied"], [x, math.nan])
    assert fmu.step(3 * H, H) == WARNING
    after = fmu.get_state()
    blob = fmu.serialize(after)
    fmu.set(["u_applied"], [0.7])
    # Restored after the warning: u_applied is the NaN again, and a NaN step is silent.
    fmu.set_state(after)
    assert math.isnan(fmu.get(["u_applied"])[0])
    assert fmu.step(4 * H, H) == OK
    # Restored from before it: the first substitution warns again.
    fmu.set_state(before)
    fmu.set(["x1", "u_applied"], [x, math.inf])
    assert fmu.step(3 * H, H) == WARNING
    # Through the serialized form as well, NaN and count included.
    restored = fmu.deserialize(blob)
    fmu.set_state(restored)
    assert math.isnan(fmu.get(["u_applied"])[0])
    assert fmu.step(4 * H, H) == OK
    assert fmu.deserialize(with_layout_version(blob, 4)) is not None
    for old in (1, 2, 3):
        n = len(fmu.logged.messages)
        with pytest.raises(FMICallException):
            fmu.deserialize(with_layout_version(blob, old))
        errors = [m for st, _, m in fmu.logged.messages[n:] if st == ERROR]
        assert errors and f"layout version {old}" in errors[-1], errors


# --- replaying a log the FMU did not produce ----------------------------------------------------

REPLAY_STEPS = 2000


def record_log(steps=REPLAY_STEPS, d=0.2):
    """A closed loop the FMU has no part in: the RK4 plant (TRUE) from 0.1 rad, driven by the
    backstepping QP law of reference.terms at c1 = c2 = 3 with the true model (no estimator, no
    network), tracking a sum of sines, under a constant disturbance d. Rows (t, x1, x2, x2_dot,
    force held over the last step), the last column 0 in the first row."""
    p = dict(ref.DEFAULTS, c1=3.0, c2=3.0)
    state = np.array([0.1, 0.0, 0.0, 0.0])
    force, rows = 0.0, []
    for k in range(steps + 1):
        t = k * H
        x2_dot = ref.pole_derivative(state, force, d)[1]
        rows.append((t, state[0], state[1], x2_dot, force))
        force = ref.terms(p, state[0], state[1], *sine(t))["u_qp"]
        state = ref.rk4(state, force, d, H)
    return np.array(rows)


@pytest.fixture(scope="module")
def log():
    rows = record_log()
    assert np.max(np.abs(rows[:, 1])) < math.pi / 4  # where reference.sin/cos are the FMU's
    assert np.ptp(rows[:, 4]) > 5.0
    return rows


def reference_estimates(log, sources, commands=None):
    """reference.Estimator (default mode, model MODEL) fed the log: the force u_applied where
    `sources` says input, else the command (commands[k], the FMU's u at row k). Returns its
    estimates [theta1..3, d] before each row's sample: those the FMU shows at that row."""
    assert commands is not None or not np.any(np.asarray(sources) == 0), "commands needed"
    est = estimator()
    history = []
    steps = step_sizes(log)
    for k, (t, x1, x2, x2_dot, u_applied) in enumerate(log):
        history.append(est.z.copy())
        u = math.nan if commands is None else commands[k]
        est.sample(x1, x2, x2_dot, u, steps[k], measured=False, u_applied=u_applied,
                   force_source=sources[k])
    return np.array(history)


def step_sizes(log):
    """The steps an importer takes on the log's grid: t[k+1] - t[k] (fmpy and fmusim step to
    start + (k + 1) * interval, so a step is within an ulp or so of H, not H)."""
    t = log[:, 0]
    return np.append(t[1:] - t[:-1], H)


def replay(fmu, log, sources):
    """The log into a fresh FMU at its defaults but for the model MODEL, open loop (its u goes
    nowhere; the reference inputs are 0), force_source per row. Returns the estimates before
    each row's step and the FMU's u at each row."""
    fmu.init(reals=dict(MODEL, x1=log[0, 1], x2=log[0, 2], x2_dot=log[0, 3]),
             ints=dict(force_source=int(sources[0])))
    current = int(sources[0])
    estimates, commands = [], []
    steps = step_sizes(log)
    for k, (t, x1, x2, x2_dot, u_applied) in enumerate(log):
        if int(sources[k]) != current:
            current = int(sources[k])
            fmu.set_int(["force_source"], [current])
        fmu.set(["x1", "x2", "x2_dot", "u_applied"], [x1, x2, x2_dot, u_applied])
        u, *z = fmu.get(["u"] + EST)
        estimates.append(z)
        commands.append(u)
        if k < len(log) - 1:
            assert fmu.step(t, steps[k]) == OK
    return np.array(estimates), np.array(commands)


def relative_error(estimates):
    """|theta_hat - theta| / theta of theta2 and theta3 at the end of the replay."""
    truth = ref.theta_of(**TRUE)
    return np.abs(estimates[-1, 1:3] - truth[1:3]) / truth[1:3]


# Measured (both FMI versions, the same bits): with the measured force the relative errors of
# theta2 and theta3 after 2 s are 9.1e-4 and 7.0e-5, from 0.33 and 0.56 at the prior (what is
# left is the prior's pull and the O(h^2) error of the finite difference against the midpoint
# regressor; d_hat ends at 0.201 for the true 0.2); with the FMU's own command 0.86 and 0.93,
# theta2 and theta3 a seventh of the truth (the command of a 1.5 times wrong model, computed for a zero reference, has
# little to do with the force that acted, and d_hat and the box bounds absorb the difference).
# The bound for the measured force, 1 %, is about ten times the larger error there; the command's,
# 50 %, is fifty times that bound and well below what the command gives.
CLOSE, FAR = 1e-2, 0.5
# With the command the replay drives the informed filter onto its box bound theta2 = 0.1 with
# |d_hat| near 10 rad/s^2 and a jump test firing at most samples; there the reference itself,
# fed one sample with x2 one ulp larger, moves by up to 1e-6 by the end. The FMU and the
# reference agree within TOL (at 4 % of it, measured) for the first 0.95 s, before that regime;
# the comparison stops at 0.7 s.
COMMAND_AGREES = 700


def test_replay_with_the_measured_force_recovers_the_plants_theta(make, log):
    sources = np.ones(len(log), dtype=int)
    estimates, _ = replay(make(), log, sources)
    np.testing.assert_allclose(estimates, reference_estimates(log, sources), **TOL)
    # The prior is 1.5 times off; the data moved the estimates all the way.
    assert np.all(relative_error(estimates) < CLOSE), relative_error(estimates)
    start = relative_error(estimates[:1])
    assert np.all(start > 0.3), start


def test_replay_with_the_fmus_own_command_is_far_off(make, log):
    sources = np.zeros(len(log), dtype=int)
    estimates, commands = replay(make(), log, sources)
    # The FMU still does what the reference does with that (wrong) force, while that is a
    # well-posed comparison (see COMMAND_AGREES).
    n = COMMAND_AGREES
    np.testing.assert_allclose(estimates[:n], reference_estimates(log, sources, commands)[:n],
                               **TOL)
    assert np.max(relative_error(estimates)) > FAR, relative_error(estimates)


# --- the same replay through fmpy and fmusim, force_source from the CSV -----------------------

def write_csv(path, log, sources):
    """The columns time, x1, x2, x2_dot, u_applied, force_source; floats in repr, which both
    tools read back to the same double."""
    with open(path, "w") as f:
        f.write("time,x1,x2,x2_dot,u_applied,force_source\n")
        for (t, x1, x2, x2_dot, u_applied), fs in zip(log, sources):
            f.write(",".join(repr(float(v)) for v in (t, x1, x2, x2_dot, u_applied))
                    + f",{int(fs)}\n")
    return path


def fmusim_program():
    """fmusim (the Modelica Reference FMUs' importer): $FMUSIM, else on the PATH, else
    target/fmusim/fmusim (where tools/scripts/build-fmusim.sh, if present, puts it)."""
    for candidate in [os.environ.get("FMUSIM"), shutil.which("fmusim"),
                      str(ROOT / "target" / "fmusim" / "fmusim")]:
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


def run_fmpy(fmu_file, csv_path):
    result = simulate_fmu(str(fmu_file), input=read_csv(str(csv_path)), start_values=MODEL,
                          stop_time=(REPLAY_STEPS) * H, output_interval=H, output=EST)
    return np.array([[row[n] for n in EST] for row in result]), result["time"]


def run_fmusim(fmu_file, csv_path, tmp_path, extra=()):
    program = fmusim_program()
    if program is None:
        pytest.skip("fmusim is not installed (set FMUSIM or put it on the PATH)")
    out = tmp_path / f"fmusim-{csv_path.stem}.csv"
    args = [program, "--interface-type", "cs", "--start-time", "0",
            "--stop-time", repr(REPLAY_STEPS * H), "--output-interval", repr(H),
            "--input-file", str(csv_path), "--output-file", str(out)]
    for k, v in MODEL.items():
        args += ["--start-value", k, repr(v)]
    for n in EST:
        args += ["--output-variable", n]
    done = subprocess.run(args + list(extra) + [str(fmu_file)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    result = read_csv(str(out))
    return np.array([[row[n] for n in EST] for row in result]), result["time"]


FMU_FILES = {"fmi2": FMU_PATH, "fmi3": FMU3_PATH}


@pytest.mark.parametrize("tool", ["fmpy", "fmusim"])
@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_importers_replay_the_csv_with_force_source_from_the_file(version, tool, log, tmp_path,
                                                                  request):
    """fmpy and fmusim both apply the tunable Enumeration force_source (and the input
    u_applied) from the CSV: all 1 gives the reference's estimates with the measured force (to
    1e-9; fmusim writes %.16g, fmpy the doubles), all 0 a run far from it, and a CSV switching
    to 0 over [0.3 s, 0.5 s) and [1.0 s, 1.2 s) the reference fed the FMU's command in those
    segments (the command from a step-by-step replay of the same CSV through fmpy's FMU
    classes, which the tool's run equals to its output format)."""
    fmu_file = FMU_FILES[version]

    def run(sources, name):
        path = write_csv(tmp_path / f"{name}.csv", log, sources)
        if tool == "fmpy":
            estimates, time = run_fmpy(fmu_file, path)
        else:
            estimates, time = run_fmusim(fmu_file, path, tmp_path)
        assert len(time) == len(log)
        np.testing.assert_allclose(time, log[:, 0], rtol=0, atol=1e-12)
        return estimates

    ones = np.ones(len(log), dtype=int)
    measured = run(ones, "input")
    np.testing.assert_allclose(measured, reference_estimates(log, ones), **TOL)
    assert np.all(relative_error(measured) < CLOSE)

    command = run(np.zeros(len(log), dtype=int), "command")
    assert np.max(relative_error(command)) > FAR

    switching = np.ones(len(log), dtype=int)
    switching[300:500] = switching[1000:1200] = 0
    mixed = run(switching, "switching")
    make = (request.getfixturevalue("make_slave") if version == "fmi2"
            else request.getfixturevalue("make_slave3"))
    vr = request.getfixturevalue("vr" if version == "fmi2" else "vr3")
    stepwise, commands = replay((Fmi2 if version == "fmi2" else Fmi3)(make(), vr), log, switching)
    expected = reference_estimates(log, switching, commands)
    np.testing.assert_allclose(stepwise, expected, **TOL)
    np.testing.assert_allclose(mixed, stepwise, rtol=2e-15, atol=1e-15)
    # The switch is seen: up to row 300 the same as all-input, after it not.
    np.testing.assert_allclose(mixed[:301], measured[:301], rtol=2e-15, atol=1e-15)
    assert np.max(np.abs(mixed[301:, 1:3] - measured[301:, 1:3])) > 1e-2


# --- the plants' output u_applied, and PrnnAbc reading it -------------------------------------

class Plant:
    """A plant FMU (CartPole or CartPoleRapier) of either FMI version through fmpy's classes."""

    def __init__(self, version, model, start=None, name="plant"):
        path = (FMU_PATH.parent if version == "fmi2" else FMU_PATH.parent / "fmi3") / f"{model}.fmu"
        self.version = version
        self.md = read_model_description(str(path))
        self.dir = tempfile.mkdtemp(prefix=f"{model}-force-")
        extract(str(path), self.dir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        cls = FMU2Slave if version == "fmi2" else FMU3Slave
        self.s = cls(guid=self.md.guid, unzipDirectory=self.dir,
                     modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate()
        start = dict(start or {})
        if version == "fmi2":
            self.s.setupExperiment(startTime=0.0)
            self.s.enterInitializationMode()
            self.s.setReal([self.vr[k] for k in start], list(start.values()))
        else:
            self.s.enterInitializationMode(startTime=0.0)
            self.s.setFloat64([self.vr[k] for k in start], list(start.values()))
        self.s.exitInitializationMode()

    def set(self, **values):
        refs = [self.vr[k] for k in values]
        (self.s.setReal if self.version == "fmi2" else self.s.setFloat64)(refs,
                                                                          list(values.values()))

    def get(self, *names):
        refs = [self.vr[k] for k in names]
        return (self.s.getReal if self.version == "fmi2" else self.s.getFloat64)(refs)

    def step(self, t, h):
        self.s.doStep(t, h)

    def close(self):
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


PLANTS = [(v, m) for v in ("fmi2", "fmi3") for m in ("CartPole", "CartPoleRapier")]
PLANT_IDS = [f"{v}-{m}" for v, m in PLANTS]


@pytest.mark.parametrize("version, model", PLANTS, ids=PLANT_IDS)
def test_plant_u_applied_is_the_force_held_over_the_last_step(version, model):
    """vr 15, an output in N; 0 before the first step; after a step exactly the u held over it;
    setting u at a communication point does not change it (no direct feedthrough, and the
    ModelStructure lists no dependency for it)."""
    plant = Plant(version, model, {"x1_0": 0.1})
    try:
        v = {x.name: x for x in plant.md.modelVariables}["u_applied"]
        assert (v.valueReference, v.causality) == (15, "output")
        assert v.unit == "N" or (v.declaredType is not None and v.declaredType.unit == "N")
        assert [d.name for d in (next(o for o in plant.md.outputs
                                      if o.variable.name == "u_applied").dependencies or [])] == []
        assert plant.get("u_applied") == [0.0]
        plant.set(u=3.25, d=0.0)
        assert plant.get("u_applied") == [0.0]
        t = 0.0
        for k in range(200):
            u = 4.0 * math.sin(0.05 * k) + 1e-3 / 3.0
            plant.set(u=u, d=0.01 * k)
            plant.step(t, H)
            t += H
            assert plant.get("u_applied") == [u], k
            plant.set(u=-u - 1.0)  # moves the next step's force, not the last one's
            assert plant.get("u_applied") == [u], k
    finally:
        plant.close()


@pytest.mark.parametrize("actuated", [False, True], ids=["direct", "actuator"])
@pytest.mark.parametrize("version, model", PLANTS, ids=PLANT_IDS)
def test_prnn_abc_reads_the_plants_u_applied(version, model, actuated, request):
    """PrnnAbc (force_source = input, model MODEL) regulating the plant FMU, its u_applied
    connected to the plant's. With the force going straight to the plant the outputs are the
    bits of force_source = command; through an actuator (0.8 u + 0.3 reaches the plant) the
    estimates are those of reference.Estimator fed the plant's samples and its u_applied, not
    those of the command run."""
    fixtures = ("make_slave", "vr") if version == "fmi2" else ("make_slave3", "vr3")
    make_slave, vr = (request.getfixturevalue(f) for f in fixtures)
    Adapter = Fmi2 if version == "fmi2" else Fmi3
    act = actuator if actuated else (lambda u: u)

    def run(force_source, est=None):
        plant = Plant(version, model, {"x1_0": 0.2})
        fmu = Adapter(make_slave(), vr)
        fmu.init(reals=dict(MODEL, x1=0.2), ints=dict(force_source=force_source))
        outputs = []
        try:
            for k in range(1500):
                t = k * H
                x1, x2, x2_dot, u_applied = plant.get("x1", "x2", "x2_dot", "u_applied")
                fmu.set(INPUTS, [x1, x2, x2_dot, *sine(t), u_applied])
                out = fmu.get(OUT)
                outputs.append(out)
                if est is not None:
                    np.testing.assert_allclose(out[-4:], est.z, **TOL, err_msg=f"t = {t}")
                    est.sample(x1, x2, x2_dot, out[0], H, measured=False, u_applied=u_applied,
                               force_source=force_source)
                plant.set(u=act(out[0]), d=disturbance(t))
                assert fmu.step(t, H) == OK
                plant.step(t, H)
        finally:
            plant.close()
        return np.array(outputs)

    given = run(1, est=estimator() if actuated else None)
    command = run(0)
    theta3 = OUT.index("theta3_hat")
    if actuated:
        assert np.max(np.abs(given[:, theta3] - command[:, theta3])) > 0.05
    else:
        assert np.array_equal(given, command)
        assert np.ptp(given[:, theta3]) > 1e-2
