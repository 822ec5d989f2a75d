"""Type stubs of tidepool._native, the Rust extension (re-exported by tidepool)."""

from os import PathLike
from typing import Any, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

StrPath = Union[str, PathLike]
CellLike = Union[Tuple[int, int], Sequence[int], npt.NDArray[np.integer]]
ArrayLike = npt.ArrayLike
Cells = npt.NDArray[np.int64]
"""An int64 (k, 2) array of (col, row)."""

class TidepoolError(Exception):
    """Any error of the Tidepool library; the message is the library's own text."""

class InvalidInputError(TidepoolError, ValueError):
    """Bad input (an argument out of range, a malformed file); names the argument or file."""

class PlannerError(TidepoolError):
    """A planner failed a decision; a Python planner's exception is the ``__cause__``."""

class Field:
    """Values on a grid of cols x rows cells and which cells are land (immutable)."""

    def __init__(
        self,
        values: ArrayLike,
        *,
        dx_m: float = 10.0,
        dy_m: Optional[float] = None,
        land: Optional[ArrayLike] = None,
        lon0: Optional[float] = None,
        lat0: Optional[float] = None,
    ) -> None:
        """A field from a (rows, cols) array (row 0 south, column 0 west) on dx_m x dy_m cells."""
    @property
    def cols(self) -> int:
        """Columns (west to east)."""
    @property
    def rows(self) -> int:
        """Rows (south to north)."""
    @property
    def dx_m(self) -> float:
        """Metres between neighbouring cell centres east-west."""
    @property
    def dy_m(self) -> float:
        """Metres between neighbouring cell centres north-south."""
    @property
    def lon0(self) -> float:
        """Longitude of the south-west cell, degrees."""
    @property
    def lat0(self) -> float:
        """Latitude of the south-west cell, degrees."""
    @property
    def shape(self) -> Tuple[int, int]:
        """(rows, cols), the shape of values."""
    @property
    def values(self) -> npt.NDArray[np.float64]:
        """Read-only float64 (rows, cols) view of the values (no copy); NaN on land."""
    @property
    def land(self) -> npt.NDArray[np.bool_]:
        """Read-only bool (rows, cols) land flags (all False without land)."""
    @property
    def has_land(self) -> bool:
        """True when some cell is land."""
    @property
    def water_count(self) -> int:
        """Cells that are water."""
    def at(self, col: int, row: int) -> float:
        """The value at (col, row), NaN on land; an error off the grid."""
    def coords(self, frame: str = "grid") -> npt.NDArray[np.float64]:
        """Every cell's coordinates in flat-index order, (rows*cols, 2), in m, deg or grid units."""
    def lonlat(self, col: int, row: int) -> Tuple[float, float]:
        """Longitude and latitude of a cell."""
    def to_json(self) -> str:
        """The field as the project's JSON."""
    @staticmethod
    def from_json(text: str) -> Field:
        """A field from the project's JSON."""
    def to_csv(self) -> str:
        """The field as the original study's CSV."""
    @staticmethod
    def from_csv(text: str) -> Field:
        """A field from the original study's CSV text."""
    @staticmethod
    def read(path: StrPath) -> Field:
        """Reads a field file: .json as JSON, anything else as the original CSV."""
    def write(self, path: StrPath) -> None:
        """Writes the field: .json as JSON, anything else as the original CSV."""
    def __eq__(self, other: object) -> bool: ...

class Scenario:
    """One scenario of a set: number, family, true field and how it was made."""

    def __init__(self, id: int, field: Field, *, family: str = "field") -> None:
        """A scenario of one's own: field numbered id (family gp, mixture or field)."""
    @property
    def id(self) -> int:
        """Scenario number (1-based)."""
    @property
    def family(self) -> str:
        """gp, mixture or field."""
    @property
    def field(self) -> Field:
        """The true field."""
    @property
    def file(self) -> str:
        """File name inside a scenario folder."""
    @property
    def seed(self) -> Optional[int]:
        """The scenario's own seed, when generated."""
    @property
    def spec(self) -> Optional[dict]:
        """How it was generated (the manifest's spec), or None."""

def generate_scenarios(
    seed: int = 1,
    *,
    per_family: int = 6,
    cols: int = 41,
    rows: int = 21,
    mixture_sd: Optional[Tuple[float, float]] = None,
    mixture_components: Optional[Tuple[int, int]] = None,
    mixture_elongation: Optional[Tuple[float, float]] = None,
) -> list[Scenario]:
    """per_family GP draws then per_family mixtures from seed, as `tidepool scenarios` makes them."""

def paper_scenarios(seed: int = 1) -> list[Scenario]:
    """The paper's twelve scenarios from seed."""

def write_scenarios(dir: StrPath, scenarios: Sequence[Scenario], master_seed: Optional[int] = None) -> None:
    """Writes a scenario folder (field CSVs and manifest.json) the command line reads."""

def load_scenarios(dir: StrPath) -> list[Scenario]:
    """Reads a scenario folder; the reader's assumptions are issued as warnings."""

class View:
    """What a planner may see before choosing the next waypoint (a snapshot, never the truth)."""

    @staticmethod
    def from_json(line: str) -> View:
        """The same View from one `view` line of the exec protocol."""
    def to_json(self) -> str:
        """This view as the exec protocol's `view` line."""
    @property
    def cols(self) -> int:
        """Columns of the grid."""
    @property
    def rows(self) -> int:
        """Rows of the grid."""
    @property
    def dx_m(self) -> float:
        """Metres between cell centres east-west."""
    @property
    def dy_m(self) -> float:
        """Metres between cell centres north-south."""
    @property
    def start(self) -> Tuple[int, int]:
        """The start cell."""
    @property
    def position(self) -> Tuple[int, int]:
        """Where the vehicle is (the last waypoint, or the start)."""
    @property
    def budget_left(self) -> int:
        """Cells that may still be revealed."""
    @property
    def waypoints_left(self) -> int:
        """Waypoints that may still be set."""
    @property
    def metres_left(self) -> Optional[float]:
        """Track length left under a budget in metres, else None."""
    @property
    def waypoints(self) -> Cells:
        """Waypoints so far, int64 (k, 2)."""
    @property
    def sample_cells(self) -> Cells:
        """Cells sampled so far in collection order, int64 (n, 2)."""
    @property
    def sample_values(self) -> npt.NDArray[np.float64]:
        """Values sampled, float64 (n,)."""
    @property
    def land(self) -> Optional[npt.NDArray[np.bool_]]:
        """Land flags (rows, cols), or None without land."""
    @property
    def revealed(self) -> npt.NDArray[np.bool_]:
        """Revealed flags (rows, cols)."""
    def can_visit(self, col: int, row: int) -> bool:
        """True when (col, row) may be the next waypoint: on the grid, water, reachable."""
    def would_reveal(self, col: int, row: int) -> Cells:
        """The cells setting (col, row) next would reveal, in travel order."""
    def route(self, col: int, row: int) -> Optional[Cells]:
        """The cells travelled to (col, row), or None when it cannot be reached."""
    def __eq__(self, other: object) -> bool: ...

class Reveal:
    """What one tell revealed."""

    @property
    def cells(self) -> Cells:
        """Newly revealed cells in travel order, int64 (k, 2)."""
    @property
    def values(self) -> npt.NDArray[np.float64]:
        """Their true values, float64 (k,)."""
    @property
    def truncated(self) -> bool:
        """True when the budget cut the leg short."""
    def samples(self) -> list[Tuple[int, int, float]]:
        """The samples as (col, row, value)."""
    def __len__(self) -> int: ...

class Mission:
    """A mission over a true field (core's Mission), driven by view() and tell()."""

    def __init__(
        self,
        field: Field,
        *,
        budget: int = 190,
        max_waypoints: int = 40,
        start: Optional[CellLike] = None,
        budget_m: Optional[float] = None,
    ) -> None:
        """A mission with these rules (start default: the top-left cell)."""
    def view(self) -> View:
        """What a planner may see now."""
    def tell(self, waypoint: CellLike) -> Reveal:
        """Travels to waypoint by the path rule; what it revealed."""
    @property
    def done(self) -> bool:
        """True once the budget or the waypoint limit is used up."""
    def finish(self) -> None:
        """Ends the mission early."""
    def record(self, *, scenario: int, who: str, kind: str = "robot", seed: int = 0) -> RunRecord:
        """The finished mission as a run record, as simulate writes it."""
    @property
    def samples(self) -> list[Tuple[int, int, float]]:
        """Samples so far as (col, row, value)."""
    @property
    def sample_cells(self) -> Cells:
        """Cells sampled so far, int64 (n, 2)."""
    @property
    def sample_values(self) -> npt.NDArray[np.float64]:
        """Values sampled so far, float64 (n,)."""
    @property
    def waypoints(self) -> Cells:
        """Waypoints set so far."""
    @property
    def track(self) -> Cells:
        """Every cell travelled, the start first."""
    @property
    def position(self) -> Tuple[int, int]:
        """The current position."""
    @property
    def start(self) -> Tuple[int, int]:
        """The start cell."""
    @property
    def budget_left(self) -> int:
        """Cells that may still be revealed."""
    @property
    def budget(self) -> int:
        """The cell budget."""
    @property
    def max_waypoints(self) -> int:
        """The waypoint limit."""
    @property
    def budget_m(self) -> Optional[float]:
        """The budget of track length in metres, or None."""
    @property
    def travelled_m(self) -> float:
        """Track length travelled so far, metres."""

class RunRecord:
    """A complete run over one scenario (core's RunRecord)."""

    @property
    def scenario(self) -> int:
        """Scenario number (1-based)."""
    @property
    def who(self) -> str:
        """Who chose: a planner's name or a participant's code."""
    @property
    def kind(self) -> str:
        """robot, human or agent."""
    @property
    def seed(self) -> int:
        """Master seed of the run's random stream."""
    @property
    def start(self) -> Tuple[int, int]:
        """The start cell."""
    @property
    def waypoints(self) -> Cells:
        """Waypoints in order."""
    @property
    def sample_cells(self) -> Cells:
        """Cells sampled in collection order."""
    @property
    def sample_values(self) -> npt.NDArray[np.float64]:
        """The values sampled."""
    @property
    def steps(self) -> list[dict]:
        """One dict per waypoint."""
    @property
    def planner_options(self) -> Optional[dict]:
        """The built-in planner's options, or None."""
    @property
    def external(self) -> Optional[dict]:
        """What a planner from outside the library was (command, name, version, options)."""
    @property
    def rules(self) -> Optional[dict]:
        """The mission's rules."""
    @property
    def travelled_m(self) -> Optional[float]:
        """Track length travelled, metres."""
    @property
    def measured(self) -> bool:
        """True when the samples are measurements."""
    def to_json(self, indent: bool = False) -> str:
        """The record as the project's JSON."""
    def to_dict(self) -> dict:
        """The record as a dict."""
    @staticmethod
    def from_json(text: str) -> RunRecord:
        """A record from the project's JSON."""
    def __eq__(self, other: object) -> bool: ...

def planners() -> list[str]:
    """Every built-in planner's name, in table order."""

Fields = Union[Field, Scenario, Sequence[Union[Field, Scenario]]]

@overload
def simulate(
    planner: Any,
    fields: Union[Field, Scenario],
    *,
    budget: int = 190,
    max_waypoints: int = 40,
    start: Optional[CellLike] = None,
    budget_m: Optional[float] = None,
    seed: int = 1,
    options: Optional[dict] = None,
    scenario: int = 1,
) -> RunRecord: ...
@overload
def simulate(
    planner: Any,
    fields: Sequence[Union[Field, Scenario]],
    *,
    budget: int = 190,
    max_waypoints: int = 40,
    start: Optional[CellLike] = None,
    budget_m: Optional[float] = None,
    seed: int = 1,
    options: Optional[dict] = None,
    scenario: int = 1,
) -> list[RunRecord]:
    """Runs a planner (a built-in name, py:MODULE:CLASS, a class or an object with choose)."""

def write_runs(runs: Sequence[RunRecord], out: StrPath, fields: Optional[Fields] = None) -> None:
    """Writes runs as `tidepool simulate` does (out/<who>/scenario_NN_*)."""

def read_runs(paths: Sequence[StrPath], scenarios: Sequence[Scenario], *, samples_kind: str = "human") -> list[RunRecord]:
    """Reads run records from files and folders."""

def evaluate(
    scenarios: StrPath,
    runs: Sequence[StrPath],
    out: StrPath,
    *,
    over_time: bool = True,
    resamples: int = 10000,
    bootstrap_seed: int = 1,
    samples_kind: str = "human",
) -> str:
    """`tidepool evaluate`: scores runs, writes tables into out, returns the summary text."""

def report(
    scenarios: StrPath,
    runs: Sequence[StrPath],
    out: StrPath,
    *,
    many: Optional[StrPath] = None,
    over_time: bool = True,
    resamples: int = 10000,
    bootstrap_seed: int = 1,
) -> list[str]:
    """`tidepool report`: the study report (index.html, figures, tables) in out; the files written."""

class GP:
    """A fitted Gaussian-process regression (core's Gp)."""

    @staticmethod
    def fit(
        x: ArrayLike,
        y: ArrayLike,
        *,
        config: str = "evaluation",
        hyper: Optional[Tuple[float, float, float]] = None,
        optimize: bool = True,
        kernel: str = "se",
        restarts: int = 0,
        max_evals: int = 500,
    ) -> GP:
        """Fits a GP to y (n,) at x (n, 2), by maximum likelihood unless optimize=False."""
    def predict(self, xq: ArrayLike) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Posterior mean and standard deviation at xq (m, 2)."""
    def predict_mean(self, xq: ArrayLike) -> npt.NDArray[np.float64]:
        """Posterior mean at xq (m, 2)."""
    @property
    def hyper(self) -> Tuple[float, float, float]:
        """The fitted (ell, sf2, sn2)."""
    @property
    def lml(self) -> float:
        """Log marginal likelihood at the fitted hyperparameters."""
    @property
    def n_train(self) -> int:
        """Training points."""
    @property
    def report(self) -> dict:
        """What the fit did."""

class V4:
    """MATLAB's griddata v4 biharmonic spline (core's V4)."""

    def __init__(self, points: ArrayLike, values: ArrayLike) -> None:
        """Fits the spline through values (n,) at points (n, 2)."""
    def evaluate(self, queries: ArrayLike) -> npt.NDArray[np.float64]:
        """The spline at queries (m, 2)."""
    @property
    def weights(self) -> npt.NDArray[np.float64]:
        """The weights, one per merged data point."""
    @property
    def merged_points(self) -> int:
        """Data points after merging duplicates."""
    @property
    def rcond(self) -> float:
        """Reciprocal condition estimate."""

class Estimate:
    """A field rebuilt from samples."""

    @property
    def field(self) -> Field:
        """The estimate on every cell."""
    @property
    def var(self) -> Optional[npt.NDArray[np.float64]]:
        """GP latent variance (rows, cols), or None."""
    @property
    def fit(self) -> Optional[dict]:
        """The GP fit, or None."""
    @property
    def coords(self) -> str:
        """m, deg or grid."""

def reconstruct(
    run: RunRecord, field: Field, *, method: str = "gp", coords: str = "deg", with_variance: bool = False
) -> Estimate:
    """Rebuilds the whole field from a run's samples (v4 or the evaluation GP)."""

def rmse(estimate: Field, truth: Field) -> float:
    """Root mean squared error over the truth's water cells."""

def paper_unit(estimate: Field, truth: Field) -> float:
    """The paper's unit, sqrt(SSE) / N."""

def checkpoints_for(n: int) -> list[int]:
    """Sample counts at which the over-time series refits a run of n samples."""
