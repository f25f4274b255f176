"""The collocation's solvers as the spec knows them: their names, what each solves, and the
solver options a spec may set (an allow-list per solver).

:data:`SOLVERS` is the one list of solver names: the spec's ``collocation.solver`` literal,
the command line's ``--solver`` choices and the load-time checks read it, and the adapters of
:mod:`ocp.methods.collocation.solvers` (which run them) register under these names.  A new solver is
one :class:`SolverInfo` here and one adapter module there.

``collocation.solver_options`` reaches the solver's own option parser, and some solver options
touch the file system or load code: IPOPT's ``hsllib``/``pardisolib`` load a shared library,
``output_file`` truncates a file, ``option_file_name`` reads one, ``linear_solver: ma27`` (and
the other HSL, Pardiso and SPRAL values) load a library, ``linear_system_scaling: mc19`` too.
So a spec may set only the options listed here: numbers with their ranges and enumerations with
their values, none of which names a path or a library.  The same gate serves the command line's
``--solver-option`` (the CLI re-validates the spec with the override).

Ranges and values are IPOPT's own (``print_options_documentation yes`` of the installed IPOPT
3.14), except two upper caps on sizes IPOPT allocates as asked (``limited_memory_max_history``,
``mumps_mem_percent``); fatrop's are options CasADi's fatrop interface was seen to accept;
proxqp's those CasADi's proxqp interface reads (``proxqp_interface.cpp``), without
``backend: dense``, which stores the matrices densely.  Keys are written ``<solver>.<option>``, e.g. ``ipopt.mu_strategy``.

An integer option is stored by the solver in a C ``int`` (IPOPT's and fatrop's ``Index`` is
32 bits): a larger Python integer would wrap on the way (``max_iter: 4294967296`` becomes 0,
``4294967297`` becomes 1), so every integer range ends at :data:`INT_MAX` at most.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ocp.errors import SpecError

INF = math.inf
#: The largest value of a C ``int`` (int32), the type of every integer solver option.
INT_MAX = 2**31 - 1


@dataclass(frozen=True)
class Number:
    """A real or integer option in the interval (lo, hi) or [lo, hi] (``closed`` per end)."""

    lo: float
    hi: float
    integer: bool = False
    closed: tuple[bool, bool] = (True, True)

    def __post_init__(self):
        if self.integer and self.hi > INT_MAX:  # the solver's C int: an open upper end is INT_MAX
            object.__setattr__(self, "hi", INT_MAX)
            object.__setattr__(self, "closed", (self.closed[0], True))

    def check(self, value, path: str) -> None:
        kind = "an integer" if self.integer else "a number"
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (self.integer and not isinstance(value, int)):
            raise SpecError(path, f"expected {kind}, got {value!r}")
        if not self.integer and not math.isfinite(value):
            raise SpecError(path, f"expected a finite number, got {value!r}")
        lo_ok = value >= self.lo if self.closed[0] else value > self.lo
        hi_ok = value <= self.hi if self.closed[1] else value < self.hi
        if not (lo_ok and hi_ok):
            c_int = " (the solver's C int)" if self.integer and self.hi == INT_MAX else ""
            raise SpecError(path, f"expected {kind} in {self.describe()}{c_int}, got {value!r}")

    def describe(self) -> str:
        left = "[" if self.closed[0] else "("
        right = "]" if self.closed[1] else ")"
        if self.integer:
            return f"{left}{int(self.lo)}, {int(self.hi)}{right}"
        return f"{left}{self.lo:g}, {self.hi:g}{right}"


@dataclass(frozen=True)
class Choice:
    """An enumerated option: one of ``values`` (strings, or booleans for ``bool``)."""

    values: tuple

    def check(self, value, path: str) -> None:
        if value not in self.values or isinstance(value, bool) != isinstance(self.values[0], bool):
            raise SpecError(path, f"expected one of {list(self.values)}, got {value!r}")

    def describe(self) -> str:
        return "|".join(str(v) for v in self.values)


POS = Number(0.0, INF, closed=(False, False))           # 0 < x < inf
NONNEG = Number(0.0, INF, closed=(True, False))         # 0 <= x < inf
COUNT = Number(0, INF, integer=True, closed=(True, False))
YESNO = Choice(("yes", "no"))

IPOPT: dict[str, Number | Choice] = {
    # termination
    "tol": POS, "max_iter": COUNT, "max_wall_time": POS, "max_cpu_time": POS,
    "dual_inf_tol": POS, "constr_viol_tol": POS, "compl_inf_tol": POS,
    "acceptable_tol": POS, "acceptable_iter": COUNT, "acceptable_constr_viol_tol": POS,
    "acceptable_dual_inf_tol": POS, "acceptable_compl_inf_tol": POS, "acceptable_obj_change_tol": NONNEG,
    "diverging_iterates_tol": POS,
    # console output (never a file)
    "print_level": Number(0, 12, integer=True), "print_frequency_iter": Number(1, INF, integer=True, closed=(True, False)),
    "sb": YESNO, "print_timing_statistics": YESNO, "timing_statistics": YESNO,
    # Hessian
    "hessian_approximation": Choice(("exact", "limited-memory")),
    # capped: the history (and MUMPS' workspace below) are allocated as asked
    "limited_memory_max_history": Number(0, 1000, integer=True),
    "limited_memory_update_type": Choice(("bfgs", "sr1")),
    "limited_memory_initialization": Choice(("scalar1", "scalar2", "scalar3", "scalar4", "constant")),
    "hessian_constant": YESNO, "jac_c_constant": YESNO, "jac_d_constant": YESNO,
    # barrier parameter
    "mu_strategy": Choice(("monotone", "adaptive")),
    "mu_oracle": Choice(("probing", "loqo", "quality-function")),
    "adaptive_mu_globalization": Choice(("kkt-error", "obj-constr-filter", "never-monotone-mode")),
    "mu_init": POS, "mu_min": POS, "mu_max": POS, "mu_target": NONNEG,
    "mu_linear_decrease_factor": Number(0.0, 1.0, closed=(False, False)),
    "mu_superlinear_decrease_power": Number(1.0, 2.0, closed=(False, False)),
    "barrier_tol_factor": POS, "mehrotra_algorithm": YESNO,
    # scaling and initialization
    "nlp_scaling_method": Choice(("none", "gradient-based", "equilibration-based")),
    "nlp_scaling_max_gradient": POS,
    "obj_scaling_factor": Number(-INF, INF, closed=(False, False)),
    "bound_push": POS, "bound_frac": Number(0.0, 0.5, closed=(False, True)),
    "slack_bound_push": POS, "slack_bound_frac": Number(0.0, 0.5, closed=(False, True)),
    "bound_relax_factor": NONNEG, "honor_original_bounds": YESNO,
    "bound_mult_init_val": POS, "bound_mult_init_method": Choice(("constant", "mu-based")),
    "constr_mult_init_max": NONNEG,
    "least_square_init_primal": YESNO, "least_square_init_duals": YESNO,
    "warm_start_init_point": YESNO,
    "fixed_variable_treatment": Choice(("make_parameter", "make_parameter_nodual", "make_constraint", "relax_bounds")),
    # step computation and line search
    "linear_solver": Choice(("mumps",)),
    "mumps_mem_percent": Number(0, 10_000, integer=True), "mumps_pivtol": Number(0.0, 1.0), "mumps_pivtolmax": Number(0.0, 1.0),
    "mumps_permuting_scaling": Number(0, 7, integer=True), "mumps_pivot_order": Number(0, 7, integer=True),
    "mumps_scaling": Number(-2, 77, integer=True),
    "max_soc": COUNT, "watchdog_shortened_iter_trigger": COUNT, "accept_every_trial_step": YESNO,
    "alpha_for_y": Choice(("primal", "bound-mult", "min", "max", "full", "min-dual-infeas", "safer-min-dual-infeas",
                           "primal-and-full", "dual-and-full")),
    "recalc_y": YESNO, "kappa_d": NONNEG, "check_derivatives_for_naninf": YESNO,
    "expect_infeasible_problem": YESNO, "start_with_resto": YESNO,
    "required_infeasibility_reduction": Number(0.0, 1.0, closed=(True, False)),
}

FATROP: dict[str, Number | Choice] = {
    "tol": POS, "max_iter": COUNT, "acceptable_iter": COUNT, "mu_init": POS,
    "bound_push": POS, "bound_frac": Number(0.0, 0.5, closed=(False, True)),
    "print_level": Number(0, 12, integer=True), "linsol_perturbed_mode": Choice((True, False)),
}

# backend: dense is refused: it stores the KKT matrices densely (N² memory, past any budget)
PROXQP: dict[str, Number | Choice] = {
    "eps_abs": POS, "eps_rel": NONNEG, "max_iter": COUNT, "default_rho": POS, "default_mu_eq": POS,
    "default_mu_in": POS, "verbose": Choice((True, False)),
}

MODES = ("feasibility", "optimal")


@dataclass(frozen=True)
class SolverInfo:
    """A collocation solver as the spec layer sees it (its adapter is in :mod:`ocp.methods.collocation.solvers`).

    Attributes
    ----------
    name : str
        ``collocation.solver``'s value, and the prefix of its solver options.
    options : dict
        The allow-list of its solver options (empty: it takes none).
    path : str
        What solves the NLP, in words (``{hessian}`` is replaced by ``collocation.hessian``).
    modes : tuple of str
        The modes it solves; ``modes_reason`` says why when it is not every mode.
    square_only : bool
        It solves square systems of equations only (``auto`` then falls back for redundant arms).
    hessian_choice : bool
        ``collocation.hessian`` is a choice of its own (exact, limited-memory, equality).
    interval_derivatives : bool
        It takes the interval derivatives of ``derivatives: interval`` (else CasADi's own).
    linear_quadratic : bool
        It solves linear-quadratic problems only (no rotations, no joint space).
    """

    name: str
    options: dict
    path: str
    modes: tuple[str, ...] = MODES
    modes_reason: str = ""
    square_only: bool = False
    hessian_choice: bool = False
    interval_derivatives: bool = False
    linear_quadratic: bool = False


#: Every collocation solver, in the order of the spec's literal and the ``--solver`` choices.
SOLVERS: dict[str, SolverInfo] = {s.name: s for s in (
    SolverInfo("ipopt", IPOPT, "ipopt, {hessian} Hessian", hessian_choice=True, interval_derivatives=True),
    SolverInfo("fatrop", FATROP, "fatrop"),
    SolverInfo("proxqp", PROXQP, "proxqp", linear_quadratic=True),
    SolverInfo("newton", {}, "Newton, one sparse LU per step, limits and bounds checked on the solution",
               modes=("feasibility",), modes_reason="solves the square system of mode: feasibility only",
               square_only=True, interval_derivatives=True),
)}

#: What ``solver: auto`` runs per mode, in order of preference (the first that fits the problem).
AUTO: dict[str, tuple[str, ...]] = {"feasibility": ("newton", "ipopt"), "optimal": ("ipopt",)}


def solver_names() -> tuple[str, ...]:
    """The names of :data:`SOLVERS`, in order (the spec's literal, the CLI's choices)."""
    return tuple(SOLVERS)


def auto_solver(mode: str, options: dict, square: bool = True) -> str:
    """The solver ``solver: auto`` runs: the one solver the solver options' prefixes ask for (when
    it takes options), else the first of :data:`AUTO` for ``mode`` that fits (``square``: the
    problem is a square system)."""
    asked = {str(k).partition(".")[0] for k in options}
    if len(asked) == 1:
        name = next(iter(asked))
        if name in SOLVERS and SOLVERS[name].options:
            return name
    return next(n for n in AUTO[mode] if square or not SOLVERS[n].square_only)


#: Allowed options per collocation solver (``newton`` takes none); :data:`SOLVERS`' options at import.
ALLOWED: dict[str, dict[str, Number | Choice]] = {n: s.options for n, s in SOLVERS.items()}


def allowed_names(solver: str) -> list[str]:
    """The option keys (``<solver>.<option>``) a spec may set for ``solver``."""
    return [f"{solver}.{k}" for k in sorted(SOLVERS[solver].options)]


def check_solver_options(solver: str, options: dict, yaml_path: str = "collocation.solver_options") -> dict:
    """Validate solver options against the allow-list of ``solver``.

    Parameters
    ----------
    solver : str
        The collocation solver the options are for (a name of :data:`SOLVERS`).
    options : dict
        ``{"<solver>.<option>": value}``, as written in the spec or on the command line.
    yaml_path : str
        YAML path of the options mapping, for messages.

    Returns
    -------
    dict
        The options, unchanged (keys with their solver prefix).

    Raises
    ------
    SpecError
        An option of another solver, an option not in the allow-list (the message lists the
        allowed names), or a value of the wrong type or out of range.
    """
    if solver not in SOLVERS:
        raise SpecError("collocation.solver", f"expected one of {sorted(SOLVERS)}, got {solver!r}")
    table = SOLVERS[solver].options
    for key, value in options.items():
        path = f"{yaml_path}.{key}"
        prefix, _, name = str(key).partition(".")
        if not table:
            raise SpecError(path, f"solver {solver!r} takes no solver options")
        if prefix != solver or not name:
            raise SpecError(path, f"expected an option of the solver in use, written '{solver}.<option>' "
                                  f"(collocation.solver is {solver!r}), got {key!r}")
        if name not in table:
            import difflib

            near = difflib.get_close_matches(name, table, n=1)
            hint = f"did you mean '{solver}.{near[0]}'? " if near else ""
            raise SpecError(path, f"not an allowed {solver} option ({hint}options that can touch files or load "
                                  f"code are refused); allowed: {', '.join(allowed_names(solver))}")
        table[name].check(value, path)
    return dict(options)
