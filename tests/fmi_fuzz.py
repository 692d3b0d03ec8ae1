#!/usr/bin/env python3
"""A seeded random walk of FMI 2.0 or FMI 3.0 calls over both FMUs, straight through ctypes (no
FMI library in between), checking what the FMUs promise under hostile input:

- every status is one of OK, Warning, Discard, Error — never Fatal (a panic) and never a
  crash;
- a call that must fail (wrong state, unknown value reference, wrong type, NaN/Inf input, bad
  step, foreign or freed FMU state, truncated serialised state, wrong GUID) fails, and says why
  through the logger;
- every Real read with fmi2OK is finite;
- an FMU state taken, serialised and restored continues bit for bit;
- the whole walk replays bit for bit (the digest of every status and value read);
- no step ends past the stop time the master defined (within 1e-9 × max(1, |stop|));
- with logging off, a call that does not fail never calls the logger; with it on, every line
  comes in a category the master enabled; a category with '#' is refused and echoed as '##';
  every message writes a literal '#' as '##';
- an instance freed with FMU states still held frees them: the stale pointers are refused;
- FMI 3.0 only: fmi3DoStep's out-arguments say "no event, no termination, no early return,
  reached the end of the step", every log message comes with the instanceEnvironment its
  instance was made with, and the calls of the interface types and capabilities these FMUs do
  not have (event mode, nValues that do not match, model exchange) fail.

    python tests/fmi_fuzz.py [--fmi 3] --seed 7 --calls 100000 [--trace]

The walk speaks in FMI 2.0's terms (GetReal, SetInteger, …); for FMI 3.0 each is the call of the
variable's type (fmi3GetFloat64; fmi3SetInt32, fmi3SetUInt64 or fmi3SetInt64 for an Enumeration).

prints `calls=N digest=HEX` and exits 0, or prints the broken promise with the last calls and
exits 1. `--trace` prints every call as it is made (to find the call a crash follows).
"""

import argparse
import collections
import ctypes as C
import hashlib
import math
import os
import random
import shutil
import struct
import sys
import tempfile
import zipfile
import xml.etree.ElementTree as ET

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
FMU_DIRS = {2: os.path.join(ROOT, "target", "fmu"), 3: os.path.join(ROOT, "target", "fmu", "fmi3")}
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
INSTANTIATED, INIT, STEPPING, TERMINATED, FAILED = "instantiated", "init", "stepping", "terminated", "error"

LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)
LOGGER3 = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)
ALLOC = C.CFUNCTYPE(C.c_void_p, C.c_size_t, C.c_size_t)
FREE = C.CFUNCTYPE(None, C.c_void_p)
STEP_FINISHED = C.CFUNCTYPE(None, C.c_void_p, C.c_int)


class Callbacks(C.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ALLOC), ("freeMemory", FREE),
                ("stepFinished", STEP_FINISHED), ("componentEnvironment", C.c_void_p)]


class Broken(Exception):
    """A promise the FMU did not keep."""


class Fmu:
    """One FMU's shared library, its variables, and the C functions with their types, under
    FMI 2.0's names whatever the version."""

    def __init__(self, path, workdir, version):
        d = os.path.join(workdir, os.path.basename(path))
        with zipfile.ZipFile(path) as z:
            z.extractall(d)
        md = ET.parse(os.path.join(d, "modelDescription.xml")).getroot()
        self.version = version
        self.identifier = md.find("CoSimulation").get("modelIdentifier")
        self.guid = md.get("guid" if version == 2 else "instantiationToken").encode()
        self.variables = {}
        self.types = {}   # value reference -> the version's element name
        for v in md.find("ModelVariables"):
            if v.get("causality") == "independent":
                self.time_vr = int(v.get("valueReference"))
                continue
            element = v.find("*").tag if version == 2 else v.tag
            kind = "Real" if element in ("Real", "Float64") else "Integer"
            self.variables[v.get("name")] = (int(v.get("valueReference")), kind, v.get("causality"))
            self.types[int(v.get("valueReference"))] = element
        folder = "linux64" if version == 2 else "x86_64-linux"
        self.lib = C.CDLL(os.path.join(d, "binaries", folder, self.identifier + ".so"))
        p, vp, i, d_, u, s = C.POINTER, C.c_void_p, C.c_int, C.c_double, C.c_uint, C.c_size_t
        b = C.c_bool
        if version == 2:
            sig = {
                "fmi2Instantiate": (vp, [C.c_char_p, i, C.c_char_p, C.c_char_p, p(Callbacks), i, i]),
                "fmi2FreeInstance": (None, [vp]),
                "fmi2SetupExperiment": (i, [vp, i, d_, d_, i, d_]),
                "fmi2EnterInitializationMode": (i, [vp]), "fmi2ExitInitializationMode": (i, [vp]),
                "fmi2Terminate": (i, [vp]), "fmi2Reset": (i, [vp]),
                "fmi2GetReal": (i, [vp, p(u), s, p(d_)]), "fmi2SetReal": (i, [vp, p(u), s, p(d_)]),
                "fmi2GetInteger": (i, [vp, p(u), s, p(i)]), "fmi2SetInteger": (i, [vp, p(u), s, p(i)]),
                "fmi2DoStep": (i, [vp, d_, d_, i]),
                "fmi2SetDebugLogging": (i, [vp, i, s, p(C.c_char_p)]),
                "fmi2GetFMUstate": (i, [vp, p(vp)]), "fmi2SetFMUstate": (i, [vp, vp]),
                "fmi2FreeFMUstate": (i, [vp, p(vp)]),
                "fmi2SerializedFMUstateSize": (i, [vp, vp, p(s)]),
                "fmi2SerializeFMUstate": (i, [vp, vp, C.c_char_p, s]),
                "fmi2DeSerializeFMUstate": (i, [vp, C.c_char_p, s, p(vp)]),
            }
            for name, (restype, argtypes) in sig.items():
                f = getattr(self.lib, name)
                f.restype, f.argtypes = restype, argtypes
                setattr(self, name[4:], f)
            return
        sig = {
            "fmi3InstantiateCoSimulation":
                (vp, [C.c_char_p, C.c_char_p, C.c_char_p, b, b, b, b, p(u), s, vp, LOGGER3, vp]),
            "fmi3InstantiateModelExchange": (vp, [C.c_char_p, C.c_char_p, C.c_char_p, b, b, vp, LOGGER3]),
            "fmi3FreeInstance": (None, [vp]),
            "fmi3SetDebugLogging": (i, [vp, b, s, p(C.c_char_p)]),
            "fmi3EnterInitializationMode": (i, [vp, b, d_, d_, b, d_]), "fmi3ExitInitializationMode": (i, [vp]),
            "fmi3EnterEventMode": (i, [vp]), "fmi3EnterStepMode": (i, [vp]),
            "fmi3Terminate": (i, [vp]), "fmi3Reset": (i, [vp]),
            "fmi3GetFloat64": (i, [vp, p(u), s, p(d_), s]), "fmi3SetFloat64": (i, [vp, p(u), s, p(d_), s]),
            "fmi3GetInt32": (i, [vp, p(u), s, p(C.c_int32), s]), "fmi3SetInt32": (i, [vp, p(u), s, p(C.c_int32), s]),
            "fmi3GetInt64": (i, [vp, p(u), s, p(C.c_int64), s]), "fmi3SetInt64": (i, [vp, p(u), s, p(C.c_int64), s]),
            "fmi3GetUInt64": (i, [vp, p(u), s, p(C.c_uint64), s]),
            "fmi3SetUInt64": (i, [vp, p(u), s, p(C.c_uint64), s]),
            "fmi3GetBoolean": (i, [vp, p(u), s, p(b), s]),
            "fmi3DoStep": (i, [vp, d_, d_, b, p(b), p(b), p(b), p(d_)]),
            "fmi3GetFMUState": (i, [vp, p(vp)]), "fmi3SetFMUState": (i, [vp, vp]),
            "fmi3FreeFMUState": (i, [vp, p(vp)]),
            "fmi3SerializedFMUStateSize": (i, [vp, vp, p(s)]),
            "fmi3SerializeFMUState": (i, [vp, vp, C.c_char_p, s]),
            "fmi3DeserializeFMUState": (i, [vp, C.c_char_p, s, p(vp)]),
        }
        for name, (restype, argtypes) in sig.items():
            f = getattr(self.lib, name)
            f.restype, f.argtypes = restype, argtypes
            setattr(self, name, f)
        self.start_time = {}
        self.stop_time = {}   # handle -> the stop time the next fmi3EnterInitializationMode defines
        # FMI 2.0's names for the FMI 3.0 calls the walk makes.
        self.FreeInstance = self.fmi3FreeInstance
        self.SetDebugLogging = self.fmi3SetDebugLogging
        self.ExitInitializationMode, self.Terminate, self.Reset = (
            self.fmi3ExitInitializationMode, self.fmi3Terminate, self.fmi3Reset)
        self.GetFMUstate, self.SetFMUstate, self.FreeFMUstate = (
            self.fmi3GetFMUState, self.fmi3SetFMUState, self.fmi3FreeFMUState)
        self.SerializedFMUstateSize, self.SerializeFMUstate, self.DeSerializeFMUstate = (
            self.fmi3SerializedFMUStateSize, self.fmi3SerializeFMUState, self.fmi3DeserializeFMUState)
        self.GetReal = lambda h, vrs, n, out: self.fmi3GetFloat64(h, vrs, n, out, n)
        self.SetReal = lambda h, vrs, n, values: self.fmi3SetFloat64(h, vrs, n, values, n)
        self.EnterInitializationMode = lambda h: self.fmi3EnterInitializationMode(
            h, False, 0.0, self.start_time.get(h, 0.0), self.stop_time.get(h) is not None,
            self.stop_time.get(h) or 0.0)
        self.last_step = None

        def set_integer(h, vrs, n, values):
            # One value: the call of its variable's type (an unknown reference: Int32's).
            vr, v = vrs[0], values[0]
            element = self.types.get(vr, "Int32")
            if element == "UInt64":
                if v < 0:   # FMI 2.0 refuses a negative seed; FMI 3.0 cannot even say one
                    v = 2**64 + v
                return self.fmi3SetUInt64(h, vrs, 1, (C.c_uint64 * 1)(v), 1)
            if element == "Enumeration":
                return self.fmi3SetInt64(h, vrs, 1, (C.c_int64 * 1)(v), 1)
            return self.fmi3SetInt32(h, vrs, 1, (C.c_int32 * 1)(v), 1)
        self.SetInteger = set_integer

        def do_step(h, t, dt, no_prior):
            flags = [C.c_bool(True) for _ in range(3)]
            reached = C.c_double(math.nan)
            status = self.fmi3DoStep(h, t, dt, bool(no_prior), *[C.byref(f) for f in flags], C.byref(reached))
            self.last_step = (status, [f.value for f in flags], reached.value)
            return status
        self.DoStep = do_step

    def refs(self, causality=None, kind=None):
        return [vr for vr, k, c in self.variables.values()
                if (causality is None or c == causality) and (kind is None or k == kind)]


class Instance:
    """A live instance and the walk's model of where it stands."""

    def __init__(self, fmu, handle, callbacks, env, logging_on):
        self.fmu, self.handle, self.callbacks, self.env = fmu, handle, callbacks, env
        self.stage, self.time, self.params_bad = INSTANTIATED, 0.0, False
        self.states = []    # FMU states this instance handed out and not freed
        self.stop = None    # the stop time defined at setup, if any
        self.logging_on = logging_on
        self.categories = None   # the categories enabled (None: all)

    def logs(self, category):
        """Whether a line of a call that does not fail may go out in `category`."""
        return self.logging_on and (self.categories is None or category in self.categories)


class Walk:
    def __init__(self, seed, trace=False, version=2):
        self.rng = random.Random(seed)
        self.trace = trace
        self.version = version
        self.workdir = tempfile.mkdtemp(prefix="fmi-fuzz-")
        self.fmus = [Fmu(os.path.join(FMU_DIRS[version], n + ".fmu"), self.workdir, version)
                     for n in ("Delphin2DepthPitch", "MpcDepthPitch")]
        # FMI 3.0: each instance gets its own instanceEnvironment; the logger checks it.
        self.environments = set()
        self.foreign_environment = []
        self._logger3 = LOGGER3(self._log3)
        self.instances = []
        self.log = []
        self.digest = hashlib.sha256()
        self.recent = collections.deque(maxlen=25)
        self.calls = 0
        self.counts = collections.Counter()
        self._logger = LOGGER(self._log)
        self._alloc = ALLOC(lambda n, size: C.cast(C.create_string_buffer(max(1, n * size)), C.c_void_p).value)
        self._free = FREE(lambda p: None)

    def _log(self, env, name, status, category, message):
        self.log.append((status, message.decode(errors="replace"), category.decode(errors="replace"), env))

    def _log3(self, env, status, category, message):
        if env not in self.environments:
            self.foreign_environment.append(env)
        self.log.append((status, message.decode(errors="replace"), category.decode(errors="replace"), env))

    @staticmethod
    def check_lines(what, lines):
        for line in lines:
            if "#" in line[1].replace("##", ""):
                raise Broken(f"{what} logged a single '#' (a literal one is written '##'): {line[1]!r}")

    def close(self):
        for inst in list(self.instances):
            self.free(inst)
        shutil.rmtree(self.workdir, ignore_errors=True)

    # -- one call, with the promises every call keeps ------------------------------------
    def call(self, inst, name, *args, must_fail=False, logs=True):
        self.calls += 1
        self.counts[name] += 1
        shown = tuple(round(a, 6) if isinstance(a, float) else a for a in args
                      if not isinstance(a, (C._Pointer, C.Array, bytes)) and not hasattr(a, '_type_'))
        what = f"{inst.fmu.identifier if inst else '-'}.{name}{shown}"
        self.recent.append(what)
        if self.trace:
            print(what, flush=True)
        before = len(self.log)
        status = getattr(inst.fmu, name)(inst.handle, *args) if inst else None
        if status not in (OK, WARNING, DISCARD, ERROR):
            raise Broken(f"{what} returned status {status} (fmi2Fatal is a panic)")
        if must_fail and status < DISCARD:
            raise Broken(f"{what} must fail but returned {status}")
        lines = self.log[before:]
        self.check_lines(what, lines)
        mine = [line for line in lines if line[3] == inst.env]
        if status < ERROR and not inst.logging_on and mine:
            raise Broken(f"{what} returned {status} with logging off but called the logger: {mine}")
        for line in mine:
            if inst.logging_on and not inst.logs(line[2]):
                raise Broken(f"{what} logged in category {line[2]}, which is not enabled ({inst.categories})")
        errors_logged = not inst.logging_on or inst.logs("logStatusError")
        if status >= ERROR and logs and errors_logged and not mine:
            raise Broken(f"{what} failed with {status} but logged nothing")
        if status >= DISCARD:
            inst.stage = FAILED
        if self.foreign_environment:
            raise Broken(f"{what} logged with instanceEnvironment {self.foreign_environment[0]}, not its instance's")
        self.digest.update(f"{name}:{status};".encode())
        return status

    # -- the walk -------------------------------------------------------------------------
    def instantiate(self, fmu, guid=None, must_fail=False, event_mode=False):
        self.calls += 1
        self.counts["Instantiate"] += 1
        before = len(self.log)
        logging_on = self.rng.random() < 0.2
        env = 0x1000 + 16 * self.calls   # this instance's environment
        name = f"fuzz#{self.calls}".encode()   # a '#' the messages must double, if they echo it
        if fmu.version == 2:
            cb = Callbacks(self._logger, self._alloc, self._free, STEP_FINISHED(0), env)
            handle = fmu.Instantiate(name, 1, guid or fmu.guid, b"", C.byref(cb), 0, logging_on)
        else:
            cb = C.c_void_p(env)
            self.environments.add(cb.value)
            handle = fmu.fmi3InstantiateCoSimulation(name, guid or fmu.guid, b"/nonexistent/#/resources/", False,
                                                      logging_on, event_mode, self.rng.random() < 0.5, None, 0,
                                                      cb, self._logger3, None)
        self.check_lines(f"{fmu.identifier}.Instantiate", self.log[before:])
        if must_fail:
            if handle:
                raise Broken(f"{fmu.identifier}.fmi2Instantiate with GUID {guid} must fail")
            if len(self.log) == before:
                raise Broken(f"{fmu.identifier}.fmi2Instantiate with GUID {guid} logged nothing")
            return None
        if not handle:
            raise Broken(f"{fmu.identifier}.fmi2Instantiate failed: {self.log[before:]}")
        if not logging_on and self.log[before:]:
            raise Broken(f"{fmu.identifier}: instantiated with logging off, it called the logger: {self.log[before:]}")
        inst = Instance(fmu, handle, cb, env, logging_on)
        self.instances.append(inst)
        return inst

    def free(self, inst):
        held = self.rng.random() < 0.5   # freed with its states still held: they go with it
        if not held:
            for s in inst.states:
                self.call(inst, "FreeFMUstate", C.byref(s))
            inst.states = []
        self.calls += 1
        inst.fmu.FreeInstance(inst.handle)
        self.instances.remove(inst)
        if self.rng.random() < 0.1:
            inst.fmu.FreeInstance(inst.handle)   # twice: harmless, by promise
        # A stale state, tried before any new state can take its address: refused.
        others = [i for i in self.instances if i.fmu is inst.fmu]
        if held and inst.states and others:
            self.counts["stale state"] += 1
            self.call(others[0], "SetFMUstate", inst.states[0], must_fail=True)

    def real_values(self, n):
        pool = [0.0, 0.5, 1.0, -1.0, 3.0, 10.0, 1e-3, 1e6, -1e6, 1e308, -1e308, 2.0, 0.1]
        return [self.rng.choice(pool) * (1 if self.rng.random() < 0.5 else self.rng.random()) for _ in range(n)]

    def get_reals(self, inst, vrs):
        out = (C.c_double * len(vrs))()
        status = self.call(inst, "GetReal", (C.c_uint * len(vrs))(*vrs), len(vrs), out,
                           must_fail=inst.stage == INSTANTIATED and any(self.is_output(inst, v) for v in vrs))
        if status == OK:
            for vr, v in zip(vrs, out):
                if not math.isfinite(v):
                    raise Broken(f"{inst.fmu.identifier}: value reference {vr} read as {v} with fmi2OK")
                self.digest.update(struct.pack("<d", v))
        return status, list(out)

    def is_output(self, inst, vr):
        return any(v[0] == vr and v[2] == "output" for v in inst.fmu.variables.values())

    def set_reals(self, inst, vrs, values):
        bad = any(not math.isfinite(v) for v in values)
        params = any(inst.fmu.variables[n][2] == "parameter" for n in inst.fmu.variables
                     if inst.fmu.variables[n][0] in vrs and inst.fmu.variables[n][1] == "Real")
        outputs = any(self.is_output(inst, vr) for vr in vrs)
        fixed = params and inst.stage in (STEPPING, TERMINATED)
        return self.call(inst, "SetReal", (C.c_uint * len(vrs))(*vrs), len(vrs), (C.c_double * len(vrs))(*values),
                         must_fail=bad or fixed or outputs)

    def step(self, inst, h, t=None):
        t = inst.time if t is None else t
        dt = self.parameter(inst, "dt") if inst.fmu.identifier == "MpcDepthPitch" else None
        off_point = abs(t - inst.time) > 1e-9 * max(1, abs(inst.time))
        must_fail = inst.stage != STEPPING or not (math.isfinite(h) and h > 0) or off_point
        if inst.stop is not None and math.isfinite(h):
            must_fail |= t + h > inst.stop + 1e-9 * max(1.0, abs(inst.stop))   # past the stop time
        if inst.fmu.identifier == "Delphin2DepthPitch":
            must_fail |= h > 1e6 * self.parameter(inst, "max_step") * 1.000001   # 10⁶ sub-steps
        elif dt > 0:   # (a dt <= 0 was refused when the model was built)
            k = math.floor(inst.time / dt + 1e-6)
            must_fail |= inst.time + h > (k + 1) * dt + 1e-6 * dt             # skips a sample
        status = self.call(inst, "DoStep", t, h, 1, must_fail=must_fail)
        if status == OK:
            inst.time = t + h
        if inst.fmu.version == 3:
            _, flags, reached = inst.fmu.last_step
            if status == OK and (any(flags) or reached != t + h):
                raise Broken(f"{inst.fmu.identifier}.fmi3DoStep({t}, {h}) said event/terminate/early {flags}, "
                             f"reached {reached}")
        return status

    def transition(self, inst, name, after, must_fail=False):
        """A state-changing call; on fmi2OK the instance is in state `after`."""
        if name == "EnterInitializationMode" and inst.fmu.version == 3 and inst.stage == INSTANTIATED:
            inst.fmu.stop_time[inst.handle] = self.stop_time()
        status = self.call(inst, name, must_fail=must_fail)
        if status == OK:
            inst.stage = after
            if name == "EnterInitializationMode" and inst.fmu.version == 3:
                inst.stop = inst.fmu.stop_time.get(inst.handle)
        return status

    def stop_time(self):
        """No stop time mostly; else one that a run reaches, exactly or between samples."""
        return self.rng.choice([None, None, None, 0.3, 1.0, 2.05, 30.0])

    def set_debug_logging(self, inst):
        """Logging on or off, for all categories or some; a category with '#' is refused and
        comes back in the message as '##'."""
        on = self.rng.random() < 0.5
        names = ["logStatusError", "logStatusWarning", "logAll"]
        chosen = [] if self.rng.random() < 0.3 else self.rng.sample(names, self.rng.randrange(1, 4))
        bad = self.rng.random() < 0.1
        if bad:
            chosen = chosen + ["cat#x"]
        array = (C.c_char_p * max(1, len(chosen)))(*[c.encode() for c in chosen])
        before = len(self.log)
        status = self.call(inst, "SetDebugLogging", int(on), len(chosen), array, must_fail=bad)
        if bad:
            refusals = [line for line in self.log[before:] if line[3] == inst.env and line[0] >= ERROR]
            if refusals and "cat##x" not in refusals[-1][1]:
                raise Broken(f"the refusal of category `cat#x` does not echo it as `cat##x`: {refusals[-1][1]!r}")
        elif status == OK:
            inst.logging_on, inst.categories = on, (set(chosen) or None)
        return status

    def parameter(self, inst, name):
        """A Real parameter's value, read past the walk (not a call of the walk)."""
        out = (C.c_double * 1)()
        inst.fmu.GetReal(inst.handle, (C.c_uint * 1)(inst.fmu.variables[name][0]), 1, out)
        return out[0]

    def episode_action(self, inst):
        """One call that moves an instance on, or misuses it."""
        r = self.rng.random()
        f = inst.fmu
        if inst.stage == INSTANTIATED:
            if r < 0.3 and f.version == 2:
                stop = self.stop_time()
                status = self.call(inst, "SetupExperiment", 0, 0.0, 0.0, int(stop is not None), stop or 0.0)
                if status == OK:
                    inst.stop = stop
                return status
            if r < 0.6:
                names = [n for n, v in f.variables.items() if v[2] == "parameter"]
                name = self.rng.choice(names)
                vr, kind, _ = f.variables[name]
                if kind == "Integer":
                    value = self.rng.choice([0, 1, 2, 3, 5, 8, 80, -1, 7, 600, 2**31 - 1])
                    return self.call(inst, "SetInteger", (C.c_uint * 1)(vr), 1, (C.c_int * 1)(value))
                return self.set_reals(inst, [vr], self.real_values(1))
            return self.transition(inst, "EnterInitializationMode", INIT)
        if inst.stage == INIT:
            if r < 0.3:
                vrs = f.refs("input", "Real")
                return self.set_reals(inst, vrs, [self.rng.uniform(-1, 2) for _ in vrs])
            return self.transition(inst, "ExitInitializationMode", STEPPING)
        if inst.stage == STEPPING:
            if r < 0.35:
                vrs = f.refs("input", "Real")
                plain = self.rng.random() < 0.8
                values = [self.rng.uniform(-1, 2) for _ in vrs] if plain else self.real_values(len(vrs))
                return self.set_reals(inst, vrs, values)
            if r < 0.6:
                return self.get_reals(inst, f.refs("output", "Real"))[0]
            if r < 0.9:
                return self.step(inst, self.rng.choice([0.1, 0.1, 0.1, 0.05, 0.025]))
            if r < 0.95:
                return self.state_round_trip(inst)
            return self.transition(inst, "Terminate", TERMINATED)
        # Terminated or failed: read what may be read, or start over.
        if r < 0.3:
            return self.get_reals(inst, f.refs("output", "Real"))[0]
        status = self.call(inst, "Reset")
        if status == OK:
            inst.stage, inst.time, inst.stop = INSTANTIATED, 0.0, None
        return status

    def misuse(self, inst):
        """A call that must fail (or may, and must then say why)."""
        f = inst.fmu
        r = self.rng.randrange(12)
        if r == 0:
            return self.step(inst, self.rng.choice([0.0, -0.1, math.nan, math.inf, 1e300, 1e5]))
        if r == 1:
            return self.call(inst, "DoStep", inst.time + self.rng.choice([1.0, -0.5, math.nan]), 0.1, 1, must_fail=True)
        if r == 2:
            out = (C.c_double * 1)()
            return self.call(inst, "GetReal", (C.c_uint * 1)(9999), 1, out, must_fail=True)
        if r == 3:   # an Integer read through GetReal
            ints = f.refs(kind="Integer")
            return self.call(inst, "GetReal", (C.c_uint * 1)(ints[0]), 1, (C.c_double * 1)(), must_fail=True)
        if r == 4:
            vrs = f.refs("input", "Real")
            return self.set_reals(inst, vrs[:1], [self.rng.choice([math.nan, math.inf, -math.inf])])
        if r == 5:
            outs = f.refs("output", "Real")
            return self.set_reals(inst, outs[:1], [1.0])
        if 6 <= r <= 8:   # a transition, perhaps from the wrong state
            name, allowed, after = [("EnterInitializationMode", INSTANTIATED, INIT),
                                    ("ExitInitializationMode", INIT, STEPPING),
                                    ("Terminate", STEPPING, TERMINATED)][r - 6]
            return self.transition(inst, name, after, must_fail=inst.stage != allowed)
        if r == 9:   # an FMU state of the other FMU, or a pointer that was never a state
            others = [s for i in self.instances if i.fmu is not f for s in i.states]
            foreign = others[0] if others else C.c_void_p(id(self) | 0x10)
            return self.call(inst, "SetFMUstate", foreign, must_fail=True)
        if r == 10:  # a truncated or garbled serialised state
            blob = self.serialise(inst)
            if blob is None:
                return None
            cut = blob[: self.rng.randrange(len(blob))] if self.rng.random() < 0.7 else b"\x00garbage" + blob
            state = C.c_void_p()
            status = self.call(inst, "DeSerializeFMUstate", cut, len(cut), C.byref(state), must_fail=True)
            return status
        if f.version == 3 and self.rng.random() < 0.5:
            return self.misuse3(inst)
        other = self.fmus[0] if f is self.fmus[1] else self.fmus[1]
        return self.instantiate(f, guid=other.guid, must_fail=True)

    def misuse3(self, inst):
        """What only FMI 3.0 can get wrong."""
        f = inst.fmu
        r = self.rng.randrange(6)
        if r == 0:   # no event mode
            name = self.rng.choice(["fmi3EnterEventMode", "fmi3EnterStepMode"])
            return self.call(inst, name, must_fail=True)
        if r == 1:   # nValues that does not match the scalars asked for
            vrs = f.refs("output", "Real")[:2]
            return self.call(inst, "fmi3GetFloat64", (C.c_uint * 2)(*vrs), 2, (C.c_double * 3)(), 3, must_fail=True)
        if r == 2:   # a variable read with another type's function
            ints = [vr for vr, t in f.types.items() if t != "Float64"]
            return self.call(inst, "fmi3GetInt64" if f.types[ints[0]] != "Enumeration" else "fmi3GetInt32",
                             (C.c_uint * 1)(ints[0]), 1, (C.c_int64 * 1)(), 1, must_fail=True)
        if r == 3:   # time, the independent variable, is read but never set
            out = (C.c_double * 1)()
            status = self.call(inst, "fmi3GetFloat64", (C.c_uint * 1)(f.time_vr), 1, out, 1)
            if status == OK and out[0] != inst.time and inst.stage != FAILED:
                raise Broken(f"{f.identifier}: time reads {out[0]}, the instance is at {inst.time}")
            return self.call(inst, "fmi3SetFloat64", (C.c_uint * 1)(f.time_vr), 1, (C.c_double * 1)(1.0), 1,
                             must_fail=True)
        if r == 4:   # event mode asked for at instantiation, or model exchange
            if self.rng.random() < 0.5:
                return self.instantiate(f, must_fail=True, event_mode=True)
            self.calls += 1
            before = len(self.log)
            cb = C.c_void_p(0x1000 + 16 * self.calls)
            self.environments.add(cb.value)
            if f.fmi3InstantiateModelExchange(b"fuzz", f.guid, b"/", False, False, cb, self._logger3):
                raise Broken(f"{f.identifier}: fmi3InstantiateModelExchange made an instance")
            if len(self.log) == before:
                raise Broken(f"{f.identifier}: fmi3InstantiateModelExchange failed silently")
            return None
        # The flags and counts read with their own types.
        vrs = [vr for vr, t in f.types.items() if t == "Boolean"]
        if not vrs:
            return None
        out = (C.c_bool * len(vrs))()
        return self.call(inst, "fmi3GetBoolean", (C.c_uint * len(vrs))(*vrs), len(vrs), out, len(vrs),
                         must_fail=inst.stage == INSTANTIATED)

    def serialise(self, inst):
        state = C.c_void_p()
        if self.call(inst, "GetFMUstate", C.byref(state)) != OK:
            return None
        inst.states.append(state)
        size = C.c_size_t()
        if self.call(inst, "SerializedFMUstateSize", state, C.byref(size)) != OK:
            raise Broken(f"{inst.fmu.identifier}: a state it handed out has no size")
        buf = C.create_string_buffer(size.value)
        if self.call(inst, "SerializeFMUstate", state, buf, size.value) != OK:
            raise Broken(f"{inst.fmu.identifier}: a state it handed out does not serialise")
        return buf.raw

    def state_round_trip(self, inst):
        """Take a state, run on, restore the deserialised copy, run the same calls again: the
        outputs must repeat bit for bit. Every state an FMU hands out must come back."""
        blob = self.serialise(inst)
        if blob is None:
            return None
        restored = C.c_void_p()
        if self.call(inst, "DeSerializeFMUstate", blob, len(blob), C.byref(restored)) != OK:
            raise Broken(f"{inst.fmu.identifier}: its own serialised state (stage {inst.stage}) is refused: "
                         f"{self.log[-1:]}\n{blob[:2000]!r}")
        inst.states.append(restored)
        stage, time = inst.stage, inst.time
        plan = [(self.rng.uniform(-1, 2), self.rng.choice([0.1, 0.05])) for _ in range(self.rng.randrange(1, 6))]

        def run():
            seen = []
            for value, h in plan:
                if inst.stage != STEPPING:
                    break
                vrs = inst.fmu.refs("input", "Real")
                self.set_reals(inst, vrs, [value] * len(vrs))
                seen.append(self.get_reals(inst, inst.fmu.refs("output", "Real")))
                seen.append(self.step(inst, h))
            return seen

        first = run()
        if self.call(inst, "SetFMUstate", restored) != OK:
            raise Broken(f"{inst.fmu.identifier}: its own deserialised state cannot be set")
        inst.stage, inst.time = stage, time
        second = run()
        if first != second:
            raise Broken(f"{inst.fmu.identifier}: a restored state does not repeat its run: {first} vs {second}")
        return OK

    def run(self, calls):
        while self.calls < calls:
            if len(self.instances) < 2 or (len(self.instances) < 4 and self.rng.random() < 0.01):
                self.instantiate(self.rng.choice(self.fmus))
                continue
            inst = self.rng.choice(self.instances)
            r = self.rng.random()
            if r < 0.004:
                self.free(inst)
            elif r < 0.01:
                self.set_debug_logging(inst)
            elif r < 0.06:
                self.misuse(inst)
            else:
                self.episode_action(inst)
            if len(inst.states) > 6 and inst in self.instances:
                s = inst.states.pop(0)
                self.call(inst, "FreeFMUstate", C.byref(s))
        return self.digest.hexdigest()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="the FMI version of the FMUs to walk")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--trace", action="store_true")
    a = ap.parse_args()
    walk = Walk(a.seed, a.trace, a.fmi)
    try:
        digest = walk.run(a.calls)
    except Broken as e:
        print(f"BROKEN (seed {a.seed}, after {walk.calls} calls): {e}")
        print("last calls:\n  " + "\n  ".join(walk.recent))
        print(f"replay: python tests/fmi_fuzz.py --fmi {a.fmi} --seed {a.seed} --calls {walk.calls} --trace")
        return 1
    finally:
        walk.close()
    print(f"calls={walk.calls} digest={digest} " + " ".join(f"{k}={v}" for k, v in sorted(walk.counts.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
