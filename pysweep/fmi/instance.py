"""FMI 2.0 and FMI 3.0 back ends with one small method set (FMPy's layering: fmpy's public
classes make the instance; the calls on the hot path go straight through ctypes).

``open_instance(fmu_file, interface, name)`` returns an ``FMI2Instance`` or ``FMI3Instance``:

- life cycle: ``reset()``, ``free()``, ``initialize(tolerance, t, vr, values)`` (setup, set the
  given Real values before initialisation, enter/exit initialisation; for Model Exchange also the
  event iteration and continuous-time mode);
- values: ``get_reals(vr_addr, n, out_addr)``, ``set_reals(vr_addr, n, val_addr)`` (raw addresses
  of uint32 / float64 arrays; they return the FMI status, checked by the caller with ``check``);
- co-simulation: ``do_step(t, h)``; model exchange: ``set_time(t)``, ``set_states(addr, n)``,
  ``get_states(addr, n)``, ``get_derivatives(addr, n)``, ``completed_step()``;
- FMU state: ``get_state()``, ``set_state(h)``, ``free_state(h)``, ``serialize(h)``,
  ``deserialize(bytes)``.

Every failure leaves through one checked path, ``check`` / ``_translate``: an ``FMICallError``
with the function, the status and the last message the FMU logged (fmpy's ``FMICallException``
and its instantiation errors are translated). The FMU's log goes to the ``pysweep.fmi`` logger
(never to stdout).
"""
from __future__ import annotations

import ctypes
import logging
from contextlib import contextmanager

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave

from pysweep.errors import FMICallError, InputError

log = logging.getLogger("pysweep.fmi")
_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
# OK, Warning, Discard, Error, Fatal, Pending: a Discard (the FMU gave up a step) is worth a warning
_LEVEL = (logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL, logging.DEBUG)

_vp, _sz, _dbl, _int = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double, ctypes.c_int
_libc = ctypes.CDLL(None)
_libc.calloc.restype, _libc.calloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


def _proto(dll, name, *args):
    """A ctypes prototype of ``name`` in the FMU's library, independent of fmpy's own wrapper
    (which checks and logs every call in Python)."""
    addr = ctypes.cast(getattr(dll, name), ctypes.c_void_p).value
    return ctypes.CFUNCTYPE(ctypes.c_int, *args)(addr)


class _PrefixedLibrary:
    """A loaded library seen through a prefix: ``lib.fmi2X`` is its ``<prefix>fmi2X`` (one unit of a
    fused library, ``pysweep.fmi.fused``: every unit's FMI functions carry their own
    ``FMI2_FUNCTION_PREFIX``). ``_handle``: the library's (fmpy frees the library through it)."""

    def __init__(self, dll, prefix: str):
        self._dll, self._prefix, self._handle = dll, prefix, dll._handle

    def __getattr__(self, name: str):
        return getattr(self._dll, self._prefix + name)


class FMU2PrefixedModel(FMU2Model):
    """fmpy's FMI 2.0 Model Exchange class binding its functions from ``libraryPath`` under a prefix
    (its name starts with FMU2: fmpy chooses the functions to bind by the class name)."""

    def __init__(self, prefix: str, **kwargs):
        self._prefix = prefix
        super().__init__(**kwargs)

    def _loadFunctions(self):
        self.dll = _PrefixedLibrary(self.dll, self._prefix)
        super()._loadFunctions()


class _Base:
    fmi_version = ""

    def __init__(self, fmu_file, interface: str, name: str, library: tuple | None = None):
        info = fmu_file.info
        if interface not in info.identifiers:
            raise InputError(f"{fmu_file.path.name} has no {interface} interface (it has: "
                             f"{', '.join(info.interfaces) or 'none'})", value=interface,
                             rule="interface is one the FMU provides",
                             fix=f"interface={info.interfaces[0]!r}" if info.interfaces else "re-export the FMU")
        self.file, self.interface, self.name = fmu_file, interface, name
        self.me = interface == "model-exchange"
        # (path, prefix): the instance's functions are the prefixed ones of a fused library
        # (pysweep.fmi.fused), not the FMU's own binary
        self.library = library
        self.last_message = ""
        self.n_states = len(info.states)
        self._make()

    def _log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = (message or b"").decode("utf-8", "replace")
        if status >= 1:
            self.last_message = text
        log.log(_LEVEL[status] if 0 <= status < len(_LEVEL) else logging.ERROR, "[%s] %s (FMU instance %s)",
                _STATUS[status].upper() if 0 <= status < len(_STATUS) else status, text, self.name)

    def error(self, function: str, status: int, detail: str = "") -> FMICallError:
        if status >= 3:  # Error or Fatal: the instance may now be freed, no longer terminated
            self.failed = True
        name = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        msg = f"{function} returned {name} ({status})"
        if self.last_message:
            msg += f": {self.last_message}"
        if detail:
            msg += f" ({detail})"
        return FMICallError(function, status, msg)

    def check(self, function: str, status: int, detail: str = "") -> None:
        """Raise FMICallError if ``status`` is worse than Warning."""
        if status > 1:
            raise self.error(function, status, detail)

    @contextmanager
    def _translate(self, function: str):
        try:
            yield
        except FMICallException as exc:
            raise self.error(exc.function if hasattr(exc, "function") else function,
                             int(getattr(exc, "status", 3))) from None
        except FMICallError:
            raise
        except Exception as exc:  # fmpy raises plain Exception when an instance cannot be made
            raise FMICallError(function, 3, f"{function} failed: {exc}"
                               + (f": {self.last_message}" if self.last_message else "")) from None

    def get_state(self):
        with self._translate("getFMUstate"):
            return self._get_state()

    def set_state(self, h) -> None:
        with self._translate("setFMUstate"):
            self._set_state(h)

    failed = False  # a call returned Error or Fatal (FMI: then only Reset or FreeInstance)

    def free(self) -> None:
        """Terminate (unless a call failed) and free the instance (errors ignored: the instance is
        gone either way)."""
        fmu, self._fmu = getattr(self, "_fmu", None), None
        if fmu is not None:
            try:
                if not self.failed:
                    fmu.terminate()
            except Exception:
                pass
            try:
                fmu.freeInstance()
            except Exception:
                pass

    def directional_derivative(self, unknowns, knowns, seed) -> np.ndarray:
        """∂unknowns/∂knowns · seed (``GetDirectionalDerivative``), shape (len(unknowns),)."""
        u = np.ascontiguousarray(unknowns, dtype=np.uint32)
        k = np.ascontiguousarray(knowns, dtype=np.uint32)
        sd = np.ascontiguousarray(seed, dtype=float)
        out = np.zeros(len(u))
        self.check("GetDirectionalDerivative", self._dd(u.ctypes.data, len(u), k.ctypes.data, len(k),
                                                          sd.ctypes.data, out.ctypes.data))
        return out

    accepts_time_events = False  # set by a Model Exchange driver that handles them (pysweep.fmi.me)
    next_event_time = None  # the time event announced by the event iteration at initialisation

    def _event_iteration(self, update, function: str) -> None:
        """The event iteration after initialisation; time events are refused unless
        ``accepts_time_events`` (then the next one is kept in ``next_event_time``)."""
        self.next_event_time = None
        for _ in range(1000):
            needed, terminate, _, _, next_defined, next_time = update()
            if terminate:
                raise self.error(function, 3, "the FMU asked to terminate at initialisation")
            self.next_event_time = float(next_time) if next_defined and self.accepts_time_events else None
            if next_defined and not self.accepts_time_events:
                raise FMICallError(function, 3, f"{self.file.path.name} schedules time events; pysweep's "
                                   "Model Exchange driver handles none (use its co-simulation interface)")
            if not needed:
                return
        raise FMICallError(function, 3, "the event iteration did not converge in 1000 iterations")

    def read(self, vr) -> np.ndarray:
        v = np.ascontiguousarray(vr, dtype=np.uint32)
        out = np.zeros(len(v))
        if len(v):
            self.check(self._get_name, self.get_reals(v.ctypes.data, len(v), out.ctypes.data))
        return out


class FMI2Instance(_Base):
    """FMI 2.0 co-simulation or model-exchange instance."""

    fmi_version = "2.0"
    _get_name = "fmi2GetReal"

    def _make(self):
        f = self.file
        cls = FMU2Model if self.me else FMU2Slave
        cb = fmi2CallbackFunctions()
        # the logger's variadic arguments cannot reach ctypes; FMUs (ours) format before logging
        self._logger = fmi2CallbackLoggerTYPE(lambda env, inst, st, cat, msg: self._log(st, cat, msg))
        cb.logger = self._logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        self._callbacks = cb
        kw = dict(guid=f.info.token, unzipDirectory=f.unzip_dir, modelIdentifier=f.info.identifiers[self.interface],
                  instanceName=self.name)
        with self._translate("fmi2Instantiate"):
            if self.library is not None:
                if not self.me:
                    raise FMICallError("fmi2Instantiate", 3, "a fused library holds Model Exchange units only")
                self._fmu = FMU2PrefixedModel(self.library[1], libraryPath=self.library[0], **kw)
            else:
                self._fmu = cls(**kw)
            self._fmu.instantiate(callbacks=cb)
        dll, c = self._fmu.dll, self._fmu.component
        self.c = c
        self._reset = _proto(dll, "fmi2Reset", _vp)
        self._setup = _proto(dll, "fmi2SetupExperiment", _vp, _int, _dbl, _dbl, _int, _dbl)
        self._enter = _proto(dll, "fmi2EnterInitializationMode", _vp)
        self._exit = _proto(dll, "fmi2ExitInitializationMode", _vp)
        getreal = _proto(dll, "fmi2GetReal", _vp, _vp, _sz, _vp)
        setreal = _proto(dll, "fmi2SetReal", _vp, _vp, _sz, _vp)
        self.get_reals = lambda vr, n, out: getreal(c, vr, n, out)
        self.set_reals = lambda vr, n, val: setreal(c, vr, n, val)
        self.raw_get_reals = getreal
        self.raw_reinit_step_read = None
        if self.me:
            settime = _proto(dll, "fmi2SetTime", _vp, _dbl)
            setx = _proto(dll, "fmi2SetContinuousStates", _vp, _vp, _sz)
            getx = _proto(dll, "fmi2GetContinuousStates", _vp, _vp, _sz)
            getdx = _proto(dll, "fmi2GetDerivatives", _vp, _vp, _sz)
            self.raw_me = (settime, setx, getdx)
            self.set_time = lambda t: settime(c, t)
            self.set_states = lambda a, n: setx(c, a, n)
            self.get_states = lambda a, n: getx(c, a, n)
            self.get_derivatives = lambda a, n: getdx(c, a, n)
            self.raw_do_step = None
            if hasattr(dll, "fmi2GetDirectionalDerivative"):
                dd = _proto(dll, "fmi2GetDirectionalDerivative", _vp, _vp, _sz, _vp, _sz, _vp, _vp)
                self._dd = lambda u, nu, k, nk, seed, out: dd(c, u, nu, k, nk, seed, out)
        else:
            dostep = _proto(dll, "fmi2DoStep", _vp, _dbl, _dbl, _int)
            self.raw_do_step = dostep
            self.do_step = lambda t, h: dostep(c, t, h, 1)
            # reinit + step + read, in the order of FMUSystem.reinit/advance/state (pysweep.fmi.native)
            self.raw_reinit_step_read = (self._reset, self._setup, setreal, self._enter, self._exit, dostep, getreal)

    def reset(self) -> None:
        self.last_message = ""
        self.check("fmi2Reset", self._reset(self.c))
        self.failed = False

    def initialize(self, tolerance: float, t: float, vr_addr: int = 0, val_addr: int = 0, n: int = 0) -> None:
        c = self.c
        defined = 0 if tolerance is None else 1
        self.check("fmi2SetupExperiment", self._setup(c, defined, 0.0 if tolerance is None else tolerance, t, 0, 0.0))
        if n:
            self.check("fmi2SetReal", self.set_reals(vr_addr, n, val_addr))
        self.check("fmi2EnterInitializationMode", self._enter(c))
        self.check("fmi2ExitInitializationMode", self._exit(c))
        if self.me:
            with self._translate("fmi2NewDiscreteStates"):
                self._event_iteration(self._fmu.newDiscreteStates, "fmi2NewDiscreteStates")
                self._fmu.enterContinuousTimeMode()

    def completed_step(self) -> bool:
        """fmi2CompletedIntegratorStep; True if the FMU asks for event mode (not handled)."""
        with self._translate("fmi2CompletedIntegratorStep"):
            enter, terminate = self._fmu.completedIntegratorStep()
        return bool(enter or terminate)

    def _get_state(self):
        return self._fmu.getFMUstate()

    def _set_state(self, h):
        self._fmu.setFMUstate(h)

    def free_state(self, h) -> None:
        with self._translate("fmi2FreeFMUstate"):
            self._fmu.freeFMUstate(h)

    def serialize(self, h) -> bytes:
        with self._translate("fmi2SerializeFMUstate"):
            return bytes(self._fmu.serializeFMUstate(h))

    def deserialize(self, data: bytes):
        with self._translate("fmi2DeSerializeFMUstate"):
            return self._fmu.deSerializeFMUstate(data)


class FMI3Instance(_Base):
    """FMI 3.0 co-simulation or model-exchange instance."""

    fmi_version = "3.0"
    _get_name = "fmi3GetFloat64"
    # more keywords of fmpy's instantiate (co-simulation: intermediateUpdate and
    # requiredIntermediateVariables, set by pysweep.fmi.composed_cs's master)
    instantiate_keywords: dict = {}

    def _make(self):
        f = self.file
        cls = FMU3Model if self.me else FMU3Slave
        with self._translate("fmi3Instantiate"):
            self._fmu = cls(guid=f.info.token, unzipDirectory=f.unzip_dir,
                            modelIdentifier=f.info.identifiers[self.interface], instanceName=self.name)
            self._fmu.instantiate(logMessage=lambda env, st, cat, msg: self._log(st, cat, msg),
                                  **self.instantiate_keywords)
        dll, c = self._fmu.dll, self._fmu.component
        self.c = c
        self._reset = _proto(dll, "fmi3Reset", _vp)
        getf = _proto(dll, "fmi3GetFloat64", _vp, _vp, _sz, _vp, _sz)
        setf = _proto(dll, "fmi3SetFloat64", _vp, _vp, _sz, _vp, _sz)
        self.get_reals = lambda vr, n, out: getf(c, vr, n, out, n)
        self.set_reals = lambda vr, n, val: setf(c, vr, n, val, n)
        self.raw_get_reals = None
        self.raw_do_step = None
        self.raw_reinit_step_read = None
        if self.me:
            settime = _proto(dll, "fmi3SetTime", _vp, _dbl)
            setx = _proto(dll, "fmi3SetContinuousStates", _vp, _vp, _sz)
            getx = _proto(dll, "fmi3GetContinuousStates", _vp, _vp, _sz)
            getdx = _proto(dll, "fmi3GetContinuousStateDerivatives", _vp, _vp, _sz)
            self.raw_me = (settime, setx, getdx)
            self.set_time = lambda t: settime(c, t)
            self.set_states = lambda a, n: setx(c, a, n)
            self.get_states = lambda a, n: getx(c, a, n)
            self.get_derivatives = lambda a, n: getdx(c, a, n)
            if hasattr(dll, "fmi3GetDirectionalDerivative"):
                dd = _proto(dll, "fmi3GetDirectionalDerivative", _vp, _vp, _sz, _vp, _sz, _vp, _sz, _vp, _sz)
                self._dd = lambda u, nu, k, nk, seed, out: dd(c, u, nu, k, nk, seed, nk, out, nu)
        else:
            self.do_step = self._do_step

    def _do_step(self, t, h) -> int:
        try:
            _, terminate, early, _ = self._fmu.doStep(t, h)
        except FMICallException as exc:
            return int(getattr(exc, "status", 3))
        return 3 if (terminate or early) else 0

    def reset(self) -> None:
        self.last_message = ""
        self.check("fmi3Reset", self._reset(self.c))
        self.failed = False

    def initialize(self, tolerance: float, t: float, vr_addr: int = 0, val_addr: int = 0, n: int = 0) -> None:
        if n:  # FMI 3: start values may be set in the instantiated state
            self.check("fmi3SetFloat64", self.set_reals(vr_addr, n, val_addr))
        with self._translate("fmi3EnterInitializationMode"):
            self._fmu.enterInitializationMode(tolerance=tolerance, startTime=t)
        with self._translate("fmi3ExitInitializationMode"):
            self._fmu.exitInitializationMode()
        if self.me:
            with self._translate("fmi3UpdateDiscreteStates"):
                self._event_iteration(self._fmu.updateDiscreteStates, "fmi3UpdateDiscreteStates")
                self._fmu.enterContinuousTimeMode()

    def completed_step(self) -> bool:
        with self._translate("fmi3CompletedIntegratorStep"):
            enter, terminate = self._fmu.completedIntegratorStep()
        return bool(enter or terminate)

    def _get_state(self):
        return self._fmu.getFMUState()

    def _set_state(self, h):
        self._fmu.setFMUState(h)

    def free_state(self, h) -> None:
        with self._translate("fmi3FreeFMUState"):
            self._fmu.freeFMUState(h)

    def serialize(self, h) -> bytes:
        with self._translate("fmi3SerializeFMUState"):
            return bytes(self._fmu.serializeFMUState(h))

    def deserialize(self, data: bytes):
        with self._translate("fmi3DeserializeFMUState"):
            return self._fmu.deserializeFMUState(data)


def open_instance(fmu_file, interface: str, name: str, library: tuple | None = None):
    """open_instance(fmu_file, interface, name, library=None) -> FMI2Instance | FMI3Instance
    (instantiated). ``library``: ``(path, prefix)`` of a fused library (``pysweep.fmi.fused``; FMI
    2.0 Model Exchange only) whose prefixed functions the instance calls instead of the FMU's binary."""
    if interface not in ("co-simulation", "model-exchange"):
        raise InputError(f"interface {interface!r} is not co-simulation or model-exchange", value=interface,
                         rule="interface = 'co-simulation' | 'model-exchange'", fix="interface='co-simulation'")
    fmi3 = fmu_file.info.fmi_version.startswith("3")
    if fmi3 and library is not None:
        raise InputError("a fused library holds FMI 2.0 units only", value=fmu_file.path.name,
                         rule="library= with an FMI 2.0 FMU", fix="omit library=")
    return (FMI3Instance if fmi3 else FMI2Instance)(fmu_file, interface, name, library)
