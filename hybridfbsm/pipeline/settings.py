"""The typed settings of a job: one frozen dataclass per job table, parsed once when the job is read.

Each class holds its table's defaults (the field defaults, the one place
they are written) and a ``parse(table, path)`` classmethod giving one-line
ConfigErrors that name the job file, the table and the key. The keys and
value types of every table are checked first by
:func:`hybridfbsm.pipeline.job.check_job`; :func:`parse_settings` then builds
:class:`Settings`, which :func:`~hybridfbsm.pipeline.job.load_job` keeps as
``Job.settings`` before any input file is opened. The stages read
``res.job.settings.<table>``; nothing re-parses a table. Docs: docs/job.md
(the keys and their defaults), docs/architecture.md.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import SimpleNamespace

from ..errors import ConfigError
from ..reliability import NSR_MAX
from ..tpa.inversion import MAX_CONDITION, METHODS, MIN_RATIO, RULES

#: methods of the uncertainty stage (``[uncertainty] method``)
UNCERTAINTY_METHODS = ("linear", "monte_carlo", "both")
#: default draws (``n_samples``) of a linear job's first-order (Gaussian) coupled FRFs for the peak and
#: path-share bands: each costs a peak search (~25 ms); the bands are z * std, whose relative scatter is
#: 1 / sqrt(2 n) ~ 9 %
N_FIRST_ORDER = 60
#: default Monte Carlo draws (``method = "monte_carlo"`` or ``"both"``)
N_MONTE_CARLO = 200
#: keys of ``[tpa]``
TPA_KEYS = {"operational", "targets", "indicators", "channels", "regularisation", "parameter", "max_condition",
            "min_ratio", "coherence_file", "n_averages", "band_sigma", "cross_check"}
#: pole-fit weightings of ``[modal] weighting``
MODAL_WEIGHTINGS = ("rms", "coherence", "auto", "none")
#: weightings of a virtual point's channels (``[[hull.virtual_points]] weights``)
VP_WEIGHTS = ("none", "noise")
#: ``[hull] frame`` when the job gives none: the hull's axes are the global ones
HULL_FRAME = {"x": "+X", "y": "+Y"}


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


class FrozenTable(dict):
    """A read-only table (a frozen dataclass's table-valued field); it pickles, for the worker pool."""

    def _refuse(self, *args, **kwargs):
        """Refused: the settings of a job are read-only (make a new Job to change them)."""
        raise TypeError("job settings are read-only")

    __setitem__ = __delitem__ = __ior__ = _refuse
    clear = pop = popitem = setdefault = update = _refuse

    def __reduce__(self):
        return FrozenTable, (dict(self),)

    def __hash__(self):
        return hash(tuple(sorted(self.items(), key=repr)))


def _frozen(d: dict | None):
    """A read-only copy of a table (a frozen dataclass's table-valued field)."""
    return None if d is None else FrozenTable(d)


# ----------------------------------------------------------------------------- simple tables
@dataclass(frozen=True)
class OutputSettings:
    """``[output]``: report folder (relative to the job file), FRF kind and the exported DOFs."""

    folder: str = "report"
    kind: str = "accelerance"
    export: tuple = ()

    @classmethod
    def parse(cls, table: dict, path) -> OutputSettings:
        """``[output]`` (types and ``kind`` checked by :func:`~hybridfbsm.pipeline.job.check_job`)."""
        return cls(table.get("folder", cls.folder), table.get("kind", cls.kind), tuple(table.get("export", ())))


@dataclass(frozen=True)
class BandSettings:
    """``[band]``: the analysis band in Hz (both required)."""

    f_min: float
    f_max: float

    @classmethod
    def parse(cls, table: dict, path) -> BandSettings:
        """``[band]`` (values checked by :func:`~hybridfbsm.pipeline.job.check_values`)."""
        return cls(float(table["f_min"]), float(table["f_max"]))


@dataclass(frozen=True)
class VirtualPointSettings:
    """One ``[[hull.virtual_points]]``: a bearing seat's sensors and impacts (centre in m, hull frame)."""

    name: str
    node: int
    centre: tuple
    sensors: tuple
    impacts: tuple
    n_dof: int = 6
    weights: str = "none"

    @classmethod
    def parse(cls, table: dict, path, k: int = 0) -> VirtualPointSettings:
        """The ``k``-th ``[[hull.virtual_points]]`` table (from 0); ``weights`` must be "none" or "noise"."""
        weights = table.get("weights", cls.weights)
        if weights not in VP_WEIGHTS:
            raise ConfigError(f"{path}: [[hull.virtual_points]] #{k + 1} ({table['name']!r}): weights = {weights!r}: "
                              "expected 'none' or 'noise' (weights from the channels' noise, docs/job.md)")
        return cls(table["name"], int(table["node"]), tuple(float(x) for x in table["centre"]),
                   tuple(table["sensors"]), tuple(table["impacts"]), int(table.get("n_dof", cls.n_dof)), weights)


@dataclass(frozen=True)
class HullSettings:
    """``[hull]``: the measured hull FRF file, its units, frame (default :data:`HULL_FRAME`) and virtual points."""

    file: str
    units: str | None = None
    frame: object = field(default_factory=lambda: FrozenTable(HULL_FRAME))
    virtual_points: tuple = ()

    @classmethod
    def parse(cls, table: dict, path) -> HullSettings:
        """``[hull]`` with its virtual points."""
        return cls(table["file"], table.get("units"), _frozen(table.get("frame", HULL_FRAME)),
                   tuple(VirtualPointSettings.parse(t, path, k) for k, t in enumerate(table.get("virtual_points", []))))


@dataclass(frozen=True)
class ShaftSettings:
    """``[shaft]``: the shaft configuration, extra DOFs, the prediction's speed (rpm; None: standstill)."""

    config: str
    extra_dofs: tuple = ()
    speed_rpm: float | None = None

    @classmethod
    def parse(cls, table: dict, path) -> ShaftSettings:
        """``[shaft]``."""
        return cls(table["config"], tuple(table.get("extra_dofs", ())), table.get("speed_rpm"))


@dataclass(frozen=True)
class ConnectionSettings:
    """One ``[[connection]]``: a bearing joined to a hull node."""

    bearing: str
    hull_node: int
    translations_only: bool = False

    @classmethod
    def parse(cls, table: dict, path) -> ConnectionSettings:
        """One ``[[connection]]`` table."""
        return cls(table["bearing"], int(table["hull_node"]),
                   bool(table.get("translations_only", cls.translations_only)))


@dataclass(frozen=True)
class TestSettings:
    """``[test]``: the assembly test's files, node range, names, position tolerance (m), window decay (1/s)."""

    __test__ = False  # not a pytest class

    frf: str
    modal: str | None = None
    hull_nodes: tuple = (1000, 10**9)
    input_names: object = field(default_factory=FrozenTable)
    position_tolerance: float = 0.01
    window_decay: float = 0.0

    @classmethod
    def parse(cls, table: dict, path) -> TestSettings:
        """``[test]``; ``window_decay`` must be a finite rate >= 0."""
        decay = table.get("window_decay", cls.window_decay)
        if not (_finite(decay) and decay >= 0):
            raise ConfigError(f"{path}: [test] window_decay = {decay!r}: expected the exponential "
                              "window's decay rate >= 0 in 1/s (ln(1 / end value) / record length)")
        tol = float(table.get("position_tolerance", cls.position_tolerance))
        return cls(table["frf"], table.get("modal"), tuple(table.get("hull_nodes", cls.hull_nodes)),
                   _frozen(table.get("input_names", {})), tol, decay)


@dataclass(frozen=True)
class PredictionSettings:
    """``[prediction]`` of a prediction-only job: the excited shaft DOFs, outputs and input names."""

    inputs: tuple
    outputs: tuple = ()
    input_names: object = field(default_factory=FrozenTable)

    @classmethod
    def parse(cls, table: dict, path) -> PredictionSettings:
        """``[prediction]``."""
        return cls(tuple(table["inputs"]), tuple(table.get("outputs", ())), _frozen(table.get("input_names", {})))


@dataclass(frozen=True)
class PeaksSettings:
    """``[peaks]``: prominence (noise standard deviations), pairing window (fraction), least MAC."""

    prominence: float = 6.0
    freq_window: float = 0.1
    mac_min: float = 0.6

    @classmethod
    def parse(cls, table: dict, path) -> PeaksSettings:
        """``[peaks]`` (values checked by :func:`~hybridfbsm.pipeline.job.check_values`)."""
        return cls(float(table.get("prominence", cls.prominence)), float(table.get("freq_window", cls.freq_window)),
                   float(table.get("mac_min", cls.mac_min)))


@dataclass(frozen=True)
class ReliabilitySettings:
    """``[reliability]``: the largest noise-to-signal ratio of a usable virtual-point DOF."""

    nsr_max: float = NSR_MAX

    @classmethod
    def parse(cls, table: dict, path) -> ReliabilitySettings:
        """``[reliability]``; ``nsr_max`` > 0."""
        v = table.get("nsr_max", cls.nsr_max)
        if not (_finite(v) and v > 0):
            raise ConfigError(f"{path}: [reliability] nsr_max = {v!r}: expected a noise-to-signal "
                              f"ratio > 0 (default {cls.nsr_max:g})")
        return cls(float(v))


@dataclass(frozen=True)
class SweepSettings:
    """One ``[[sweep]]``: a bearing's directions varied together over log-spaced stiffnesses (N/m).

    ``name`` None: the bearing's name; ``input``: a name of ``[test] input_names``.
    """

    bearing: str
    directions: tuple
    range: tuple
    name: str | None = None
    n: int = 13
    also: tuple = ()
    input: str = "longitudinal"
    outputs: tuple = ()

    @classmethod
    def parse(cls, table: dict, path) -> SweepSettings:
        """One ``[[sweep]]`` table (values checked by :func:`~hybridfbsm.pipeline.job.check_job`)."""
        return cls(table["bearing"], tuple(table["directions"]), tuple(table["range"]), table.get("name"),
                   int(table.get("n", cls.n)), tuple(table.get("also", ())), table.get("input", cls.input),
                   tuple(table.get("outputs", ())))


# ----------------------------------------------------------------------------- stage tables
@dataclass(frozen=True)
class ModalSettings:
    """``[modal]`` (and ``[test] window_decay``): the modal identification of the test and the prediction.

    ``max_order`` None: the identification's default (about 320 poles at the top order, at most 60).
    """

    max_order: int | None = None
    weighting: str = "rms"
    close: float = 0.01
    window_decay: float = 0.0

    @classmethod
    def parse(cls, table: dict, path, test: dict | None = None) -> ModalSettings:
        """``[modal]``, with ``[test] window_decay`` from ``test``; one-line ConfigErrors naming the key."""
        from ..modal_id import default_max_order

        s = {"max_order": cls.max_order, "weighting": cls.weighting, "close": cls.close, **table}
        if s["weighting"] not in MODAL_WEIGHTINGS:
            raise ConfigError(f"{path}: [modal] weighting = {s['weighting']!r}: expected rms, coherence, auto "
                              "or none")
        if s["max_order"] is not None and not 2 <= s["max_order"] <= 100:
            raise ConfigError(f"{path}: [modal] max_order = {s['max_order']!r}: expected an integer 2-100 "
                              f"(default {default_max_order(2)} for two references)")
        if not 0 <= s["close"] < 0.1:
            raise ConfigError(f"{path}: [modal] close = {s['close']!r}: expected a relative gap 0-0.1")
        decay = TestSettings.parse({"frf": "", **(test or {})}, path).window_decay
        return cls(s["max_order"], s["weighting"], s["close"], decay)

    def as_dict(self) -> dict:
        """The settings as the dict :func:`hybridfbsm.pipeline.stages.modal.modal_settings` returns."""
        return asdict(self)


@dataclass(frozen=True)
class UncertaintySettings:
    """``[uncertainty]``: the measurement noise carried through the coupling (docs/uncertainty.md).

    ``weighting`` is ``coherence_weighting`` (default: true unless ``noise`` is given); ``n_samples``
    defaults to :data:`N_FIRST_ORDER` for ``method = "linear"``, else :data:`N_MONTE_CARLO`; ``workers``
    None: the CPU count (``workers = 0``).
    """

    method: str = "linear"
    weighting: bool = True
    n_averages: int | None = None
    noise: object = None
    n_samples: int = N_FIRST_ORDER
    seed: int = 0
    workers: int | None = None
    scheduler: str | None = None
    coherence_file: str | None = None
    where: str = ""

    @classmethod
    def parse(cls, table: dict, path) -> UncertaintySettings | None:
        """``[uncertainty]`` checked and with defaults; None when it is absent or ``enabled = false``."""
        cfg = table
        if not cfg or not cfg.get("enabled", True):
            return None
        where = f"{path}: [uncertainty]"
        method = cfg.get("method", cls.method)
        if method not in UNCERTAINTY_METHODS:
            raise ConfigError(f"{where} method = {method!r}: expected one of {', '.join(UNCERTAINTY_METHODS)}")
        noise = cfg.get("noise")
        weighting = bool(cfg.get("coherence_weighting", noise is None))
        if weighting and noise is not None:
            raise ConfigError(f"{where}: give coherence_weighting = true (with n_averages) or a noise model, not both")
        if weighting and not (isinstance(cfg.get("n_averages"), int) and cfg["n_averages"] >= 1):
            raise ConfigError(f"{where}: coherence weighting needs n_averages = an integer >= 1 (the H1 averages)")
        if noise is not None and (set(noise) - {"relative", "floor"} or not noise
                                  or not all(_finite(v) and v >= 0 for v in noise.values())):
            raise ConfigError(f"{where} noise = {noise!r}: expected {{relative = ..., floor = ...}}, numbers >= 0 "
                              "(floor in SI units of the hull FRFs' kind)")
        n = cfg.get("n_samples", N_FIRST_ORDER if method == "linear" else N_MONTE_CARLO)
        if not 2 <= n <= 20_000:
            raise ConfigError(f"{where} n_samples = {n!r}: expected an integer from 2 to 20000 (the draws of the "
                              "peak and path-share bands, and of the Monte Carlo)")
        if not 0 <= cfg.get("seed", 0) < 2**63:
            raise ConfigError(f"{where} seed = {cfg['seed']!r}: expected an integer >= 0")
        workers = cfg.get("workers", 0)
        if not 0 <= workers <= 1024:
            raise ConfigError(f"{where} workers = {workers!r}: expected 0 (the CPU count) or a number of processes")
        return cls(method, weighting, cfg.get("n_averages"), _frozen(noise), int(n), int(cfg.get("seed", 0)),
                   int(workers) or None, cfg.get("scheduler"), cfg.get("coherence_file"), where)

    def as_dict(self) -> dict:
        """The settings as the dict :func:`hybridfbsm.pipeline.stages.uncertainty.settings` returns."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["noise"] = None if self.noise is None else dict(self.noise)
        return d


@dataclass(frozen=True)
class TpaSettings:
    """``[tpa]``: operational forces by transfer path analysis (docs/tpa.md).

    ``coherence_file`` is the (table, key) naming the coherence file: ``[tpa]``'s own, else
    ``[uncertainty]``'s, else None; ``n_averages`` defaults to ``[uncertainty] n_averages``.
    """

    operational: str
    targets: list
    indicators: list = field(default_factory=list)
    channels: list = field(default_factory=list)
    regularisation: str = "tsvd"
    parameter: object = "gcv"
    max_condition: float = MAX_CONDITION
    min_ratio: float = MIN_RATIO
    band_sigma: float = 3.0
    n_averages: int | None = None
    coherence_file: tuple | None = None
    cross_check: bool = True

    @classmethod
    def parse(cls, table: dict, path, uncertainty: dict | None = None) -> TpaSettings:
        """``[tpa]`` checked (``uncertainty``: the job's ``[uncertainty]`` table); a ConfigError names the key."""
        cfg, unc = table, uncertainty or {}
        where = f"{path}: [tpa]"
        unknown = set(cfg) - TPA_KEYS
        if unknown:
            raise ConfigError(f"{where}: unknown keys {sorted(unknown)}; expected {sorted(TPA_KEYS)} (see docs/tpa.md)")
        if "operational" not in cfg:
            raise ConfigError(f"{where}: 'operational' is required (the operational spectra file; docs/tpa.md)")
        for key in ("targets", "indicators", "channels"):
            v = cfg.get(key, [])
            if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                raise ConfigError(f"{where}: {key} = {v!r}: expected an array of channel labels such as \"1005:+Y\"")
        if not cfg.get("targets"):
            raise ConfigError(f"{where}: targets = [...] is required: the channels whose path contributions you want")
        method = cfg.get("regularisation", cls.regularisation)
        if method not in METHODS:
            raise ConfigError(f"{where}: regularisation = {method!r}: expected one of {list(METHODS)}")
        parameter = cfg.get("parameter", cls.parameter)
        if isinstance(parameter, bool) or not (parameter in RULES or isinstance(parameter, (int, float))
                                               and parameter >= 0):
            raise ConfigError(f"{where}: parameter = {parameter!r}: expected \"gcv\", \"lcurve\" or a number >= 0 "
                              "(lambda relative to the largest singular value)")
        nums = {}
        for key, lo in (("max_condition", 1.0), ("min_ratio", 0.0), ("band_sigma", 0.0)):
            v = cfg.get(key, cls.__dataclass_fields__[key].default)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or v < lo:
                raise ConfigError(f"{where}: {key} = {v!r}: expected a number >= {lo:g}")
            nums[key] = float(v)
        n_avg = cfg.get("n_averages", unc.get("n_averages"))
        if n_avg is not None and (isinstance(n_avg, bool) or not isinstance(n_avg, int) or n_avg < 1):
            raise ConfigError(f"{where}: n_averages = {n_avg!r}: expected an integer >= 1 (the H1 averages)")
        coherence = (("tpa", "coherence_file") if "coherence_file" in cfg else
                     ("uncertainty", "coherence_file") if unc.get("coherence_file") else None)
        return cls(cfg["operational"], list(cfg["targets"]), list(cfg.get("indicators", [])),
                   list(cfg.get("channels", [])), method, parameter, **nums, n_averages=n_avg,
                   coherence_file=coherence, cross_check=bool(cfg.get("cross_check", True)))

    def as_dict(self) -> dict:
        """The settings as the dict :func:`hybridfbsm.pipeline.stages.tpa.settings` returns."""
        return {k: getattr(self, k) for k in ("operational", "targets", "indicators", "channels", "regularisation",
                                              "parameter", "max_condition", "min_ratio", "band_sigma",
                                              "n_averages", "coherence_file", "cross_check")}


@dataclass(frozen=True)
class IdentifySettings:
    """``[[identify]]``: the bearings and directions to estimate (``tables``, read against the connected
    bearings by :func:`hybridfbsm.bearing_id.parse_identify` once the setup is built) and the fit
    settings (``fit``; defaults :data:`hybridfbsm.bearing_id.spec.SETTINGS`, docs/bearing_id.md)."""

    tables: tuple = ()
    fit: object = None

    @classmethod
    def parse(cls, tables: list, path, band: dict | None = None) -> IdentifySettings:
        """Every ``[[identify]]`` table checked, its ``bands`` inside ``band`` (the job's ``[band]``)."""
        from ..bearing_id.spec import _settings

        class _View:  # bearing_id.spec reads a job's path and tables (it imports no job code)
            def __init__(self):
                self.path = path

        fit = _settings(_View(), tables)
        dirs = {"X", "Y", "Z", "RX", "RY", "RZ"}
        for k, t in enumerate(tables):
            where = f"{path}: [[identify]] #{k + 1}"
            names = [str(d).upper().lstrip("+") for d in t["directions"]]
            if not names or not all(isinstance(d, str) for d in t["directions"]) or not set(names) <= dirs \
                    or len(set(names)) < len(names):
                raise ConfigError(f"{where}: directions = {t['directions']!r}: expected a list of different "
                                  f"directions among {sorted(dirs)}")
            if not t["bearing"]:
                raise ConfigError(f"{where}: bearing = '': expected the name of a connected bearing")
            r = t.get("range")
            if r is not None and not (len(r) == 2 and all(_finite(v) for v in r) and 0 < r[0] < r[1]):
                raise ConfigError(f"{where}: range = {r!r}: expected [low, high] stiffnesses in N/m, 0 < low < high")
            loss = t.get("loss_factor")
            if loss is not None and not isinstance(loss, bool) and not (_finite(loss) and 0 <= loss < 1):
                raise ConfigError(f"{where}: loss_factor = {loss!r}: expected true, false or a number in [0, 1)")
        band = band or {}
        lo, hi = band.get("f_min"), band.get("f_max")
        for b in fit["bands"] or []:
            if b[0] < lo - 1e-9 or b[1] > hi + 1e-9:
                raise ConfigError(f"{path}: [[identify]] bands: [{b[0]:g}, {b[1]:g}] Hz lies beyond the job's data, "
                                  f"[band] {lo:g}-{hi:g} Hz; give bands inside it")
        return cls(tuple(_frozen(t) for t in tables), _frozen(fit))


@dataclass(frozen=True)
class CampbellSettings:
    """The interference diagram's keys: ``[operation] diagram`` (default true) and ``[modal] max_order``."""

    diagram: bool = True
    max_order: int | None = None

    @classmethod
    def parse(cls, table: dict, path, modal: dict | None = None) -> CampbellSettings:
        """``[operation] diagram`` (``modal``: the job's ``[modal]`` table)."""
        return cls(table.get("diagram", cls.diagram) is not False, (modal or {}).get("max_order"))


# ----------------------------------------------------------------------------- all of them
@dataclass(frozen=True)
class Settings:
    """Every table of a job, typed (``Job.settings``); a table the job leaves out holds its defaults,
    or None where the table has required keys or turns a stage on (``test``, ``prediction``,
    ``uncertainty``, ``tpa``, ``operation``)."""

    output: OutputSettings
    band: BandSettings | None
    hull: HullSettings | None
    shaft: ShaftSettings | None
    connection: tuple
    test: TestSettings | None
    prediction: PredictionSettings | None
    peaks: PeaksSettings
    modal: ModalSettings
    reliability: ReliabilitySettings
    sweep: tuple
    uncertainty: UncertaintySettings | None
    identify: IdentifySettings
    tpa: TpaSettings | None
    campbell: CampbellSettings
    operation: object = None       # hybridfbsm.operation.OperationSettings (the speeds) or None
    excitation: tuple = ()          # hybridfbsm.excitation.Excitation, one per [[excitation]]
    response: object = None         # stages.operate.ResponseSettings: [operation] outputs, level, ...
    title: str = "hybridfbsm validation report"  # the job's title (the report's heading)

    @property
    def hull_nodes(self) -> tuple:
        """``[test] hull_nodes``, the node range of the test's hull channels (the default without ``[test]``)."""
        return (self.test or TestSettings).hull_nodes

    @property
    def position_tolerance(self) -> float:
        """``[test] position_tolerance`` in m (the default without ``[test]``)."""
        return (self.test or TestSettings).position_tolerance

    @property
    def operating(self):
        """``[operation]`` and ``[[excitation]]`` as the operating stage takes them
        (:class:`hybridfbsm.pipeline.stages.operate.OperatingSettings`)."""
        from .stages.operate import OperatingSettings

        return OperatingSettings(self.operation, self.excitation, self.response)


def parse_settings(path: Path, spec: dict) -> Settings:
    """Every table of a job spec whose keys and types :func:`~hybridfbsm.pipeline.job.check_job` passed.

    A job always has ``[band]``, ``[hull]`` and ``[shaft]``; a partial spec (a stage test's stand-in
    job) gets None for those it lacks.
    """
    def table(name):
        return spec.get(name) or {}

    operating = None
    if spec.get("operation") is not None or spec.get("excitation"):
        from .stages.operate import parse_settings as parse_operating

        operating = parse_operating(SimpleNamespace(spec=spec, path=path))  # it reads a job's spec and path
    return Settings(
        output=OutputSettings.parse(table("output"), path),
        band=BandSettings.parse(spec["band"], path) if "band" in spec else None,
        hull=HullSettings.parse(spec["hull"], path) if "hull" in spec else None,
        shaft=ShaftSettings.parse(spec["shaft"], path) if "shaft" in spec else None,
        connection=tuple(ConnectionSettings.parse(t, path) for t in spec.get("connection", [])),
        test=TestSettings.parse(spec["test"], path) if "test" in spec else None,
        prediction=PredictionSettings.parse(spec["prediction"], path) if "prediction" in spec else None,
        peaks=PeaksSettings.parse(table("peaks"), path),
        modal=ModalSettings.parse(table("modal"), path, table("test")),
        reliability=ReliabilitySettings.parse(table("reliability"), path),
        sweep=tuple(SweepSettings.parse(t, path) for t in spec.get("sweep", [])),
        uncertainty=UncertaintySettings.parse(table("uncertainty"), path),
        identify=IdentifySettings.parse(spec.get("identify", []), path, table("band")),
        tpa=TpaSettings.parse(spec["tpa"], path, table("uncertainty")) if spec.get("tpa") else None,
        campbell=CampbellSettings.parse(table("operation"), path, table("modal")),
        operation=operating.operation if operating else None,
        excitation=operating.excitations if operating else (),
        response=operating.response if operating else None,
        title=spec.get("title", Settings.title))


__all__ = ["Settings", "parse_settings", "OutputSettings", "BandSettings", "VirtualPointSettings", "HullSettings",
           "ShaftSettings", "ConnectionSettings", "TestSettings", "PredictionSettings", "PeaksSettings",
           "ReliabilitySettings", "SweepSettings", "ModalSettings", "UncertaintySettings", "TpaSettings",
           "IdentifySettings", "CampbellSettings", "N_FIRST_ORDER", "N_MONTE_CARLO", "UNCERTAINTY_METHODS"]
