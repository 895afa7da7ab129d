"""Newton-Raphson projection of a configuration onto numerical constraints.

Lecture, *Projecting configuration on constraint*: from ``q0``, iterate

.. math:: q \\leftarrow q \\oplus \\left(-\\alpha\\, J(q)^{+} (f(q) - f_0)\\right)

until the worst residual row (inf norm) is below ``error_threshold``. Here:

* ``J^+`` is a damped least-squares pseudo-inverse ``J^T (J J^T + lambda I)^-1`` solved by
  LAPACK's Cholesky (``dposv``) on the small ``m x m`` system, or a rank-thresholded SVD
  pseudo-inverse (``dgesdd``);
* the step ``alpha`` follows a schedule (:class:`LineSearch`): constant 0.95 (the
  lecture), increasing from 0.2 to 0.95, or Armijo backtracking on ``||e||^2``;
* every iterate is clamped into the joint bounds; the Jacobian columns of coordinates
  held at a bound by the step are zeroed and the step recomputed;
* constraints may come in **priority levels**: level ``k`` is solved in the kernel of the
  levels before it (``dq += (J_k N)^+ (-e_k - J_k dq)``, ``N`` the kernel projector);
* inequality rows (``SUPERIOR``, ``INFERIOR``) take part only while violated;
* a start is abandoned (``LOCAL_MINIMUM``) as soon as the linearized constraints predict
  that the Newton direction cannot reduce the error by more than a small fraction
  (``SolverOptions.min_predicted_decrease``): the residual is nearly orthogonal to the
  range of the Jacobian, near a local minimum of the error that is not a solution;
* **explicit constraints** (:class:`~foliation.constraints.ExplicitPose`) are substituted:
  their outputs are recomputed from the inputs before each evaluation, the implicit
  Jacobians are composed with the outputs' derivatives (chain rule) and the output
  columns removed, so Newton iterates on the remaining variables only.

A projection that does not converge is an outcome (:class:`ProjectionResult` with a
:class:`ProjectionStatus`), not an error; wrong shapes raise.

**Right-hand sides.** A leaf of the constraints is a :class:`RightHandSide`, a frozen value
(:meth:`Solver.leaf` through a configuration, :meth:`Solver.parse_rhs` from the flat
layout); hot loops pass it with ``checked=False`` to :meth:`Solver.solve` and
:meth:`Solver.newton_step`, which then check nothing.

The solver owns a pinocchio ``Data`` and work buffers: it is not thread-safe.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from math import pi, sqrt

import numpy as np
import pinocchio as pin

from foliation.configuration.space import ConfigurationSpace, TangentBlock, to_space_tangent
from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.functions import ConstraintError
from foliation.constraints.implicit import ImplicitConstraint
from foliation.solver.lapack import routines

__all__ = ["LineSearch", "PseudoInverse", "SolverOptions", "ProjectionStatus", "ProjectionResult",
           "RightHandSide", "Solver"]

_dposv, _dgesdd = routines()


def _cat(xs: list, dtype) -> np.ndarray:
    return np.concatenate(xs).astype(dtype) if xs else np.zeros(0, dtype=dtype)


class LineSearch(enum.Enum):
    """Step length schedule of the Newton iterations."""

    CONSTANT = "constant"
    """``alpha`` at every step (0.95 in the lecture)."""
    INCREASING = "increasing"
    """``alpha_0 = alpha_start``, ``alpha_{k+1} = alpha - alpha_rate (alpha - alpha_k)``: small
    cautious steps first (0.2), then up to ``alpha`` (0.95)."""
    ARMIJO = "armijo"
    """Backtracking from 1, halving until ``||e||^2`` decreases by the Armijo factor."""


class PseudoInverse(enum.Enum):
    """How ``J^+ e`` is computed."""

    DAMPED = "damped"
    """``J^T (J J^T + damping I)^-1 e`` (Cholesky); robust near singularities."""
    SVD = "svd"
    """Moore-Penrose pseudo-inverse dropping singular values below
    ``rank_threshold * s_max``."""


@dataclass(frozen=True)
class SolverOptions:
    """Options of :class:`Solver`."""

    error_threshold: float = 1e-4
    """Success when every residual row is at most this in absolute value (inf norm; metres
    and radians)."""
    max_iterations: int = 40
    """Newton steps allowed."""
    line_search: LineSearch = LineSearch.ARMIJO
    """Step schedule. Armijo (the default) takes full Newton steps when they decrease the
    error (quadratic convergence near the solution) at no extra cost: the trial point's
    evaluation is reused by the next iteration. ``CONSTANT`` with ``alpha=0.95`` is the
    lecture's algorithm."""
    alpha: float = 0.95
    """Constant step, and the limit of the increasing schedule, in (0, 1]."""
    alpha_start: float = 0.2
    """First step of the increasing schedule, in (0, alpha]."""
    alpha_rate: float = 0.8
    """Increasing schedule: ``alpha_{k+1} = alpha - alpha_rate (alpha - alpha_k)``, in [0, 1)."""
    armijo_c: float = 1e-4
    """Armijo sufficient decrease: ``||e(q+)||^2 <= (1 - 2 c alpha) ||e(q)||^2``, in (0, 0.5)."""
    armijo_min_alpha: float = 1.0 / 256
    """Backtracking gives up (status ``INFEASIBLE``) below this step, in (0, 1)."""
    pseudo_inverse: PseudoInverse = PseudoInverse.DAMPED
    """Pseudo-inverse method."""
    damping: float = 1e-6
    """Damping ``lambda`` of the damped least squares (>= 0; > 0 with inequality rows)."""
    rank_threshold: float = 1e-8
    """SVD: relative threshold of the singular values kept, in [0, 1)."""
    stop_on_error_increase: bool = True
    """Constant and increasing schedules: stop (status ``ERROR_INCREASED``) as soon as the
    squared error of the first unsatisfied priority level increases."""
    min_predicted_decrease: float = 3e-3
    """Stop (status ``LOCAL_MINIMUM``) when the Newton direction ``dq`` (saturated
    columns zeroed) would, on the linearized constraints, reduce the squared error by
    less than this fraction of it: ``||e||^2 - ||e - J dq||^2 < min_predicted_decrease
    ||e||^2``. The residual is then nearly orthogonal to the range of the Jacobian: the
    iterates are approaching a local minimum of the error that is not a solution (joints
    held at their bounds, a singular configuration, constraints that cannot hold
    together), to which Gauss-Newton steps converge only linearly, until Armijo
    backtracking gives up or the iterations run out. Where the Jacobian has full row
    rank and no saturated column the prediction is the whole error and the test never
    fires. In [0, 1); 0 disables the test. On 6000 uniformly random starts of the
    grasp-ball transition target (``benchmarks/bench_projection.py``, workloads c and c')
    the default stopped about two thirds of the failing starts early (saving their last
    iterations and Armijo's final backtracking) and turned 3 of the 1069 successful
    starts into failures: a start that passes close to a local minimum and then escapes
    it is lost."""
    stall_iterations: int = 0
    """Stop (status ``INFEASIBLE``) after this many consecutive iterations that each
    fail to divide the error by ``1 / stall_ratio``: a likely local minimum, abandoned
    early. 0 disables the test."""
    stall_ratio: float = 0.5
    """See ``stall_iterations``, in (0, 1)."""
    check_bounds: bool = True
    """Report ``INFEASIBLE`` when the converged configuration is out of bounds (only the
    outputs of explicit constraints can be: the other coordinates are clamped)."""

    def __post_init__(self):
        if not (self.error_threshold > 0 and np.isfinite(self.error_threshold)):
            raise ConstraintError(f"error_threshold must be positive, got {self.error_threshold}")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 0):
            raise ConstraintError(f"max_iterations must be an integer >= 0, got {self.max_iterations!r}")
        if not isinstance(self.line_search, LineSearch):
            raise ConstraintError(f"line_search must be a LineSearch, got {self.line_search!r}")
        if not isinstance(self.pseudo_inverse, PseudoInverse):
            raise ConstraintError(f"pseudo_inverse must be a PseudoInverse, got {self.pseudo_inverse!r}")
        if not 0 < self.alpha <= 1:
            raise ConstraintError(f"alpha must be in (0, 1], got {self.alpha}")
        if not 0 < self.alpha_start <= self.alpha:
            raise ConstraintError(f"alpha_start must be in (0, alpha={self.alpha}], got {self.alpha_start}")
        if not 0 <= self.alpha_rate < 1:
            raise ConstraintError(f"alpha_rate must be in [0, 1), got {self.alpha_rate}")
        if not 0 < self.armijo_c < 0.5:
            raise ConstraintError(f"armijo_c must be in (0, 0.5), got {self.armijo_c}")
        if not 0 < self.armijo_min_alpha < 1:
            raise ConstraintError(f"armijo_min_alpha must be in (0, 1), got {self.armijo_min_alpha}")
        if not (self.damping >= 0 and np.isfinite(self.damping)):
            raise ConstraintError(f"damping must be >= 0, got {self.damping}")
        if not 0 <= self.min_predicted_decrease < 1:
            raise ConstraintError("min_predicted_decrease must be in [0, 1), "
                                  f"got {self.min_predicted_decrease}")
        if not (isinstance(self.stall_iterations, int) and self.stall_iterations >= 0):
            raise ConstraintError(f"stall_iterations must be an integer >= 0, got {self.stall_iterations!r}")
        if not 0 < self.stall_ratio < 1:
            raise ConstraintError(f"stall_ratio must be in (0, 1), got {self.stall_ratio}")
        if not 0 <= self.rank_threshold < 1:
            raise ConstraintError(f"rank_threshold must be in [0, 1), got {self.rank_threshold}")


class ProjectionStatus(enum.Enum):
    """Outcome of a projection."""

    SUCCESS = "success"
    """Every constraint satisfied within ``error_threshold`` (and within bounds)."""
    MAX_ITERATIONS = "max_iterations"
    """Not converged within ``max_iterations``."""
    ERROR_INCREASED = "error_increased"
    """A step increased the error (``stop_on_error_increase``)."""
    LOCAL_MINIMUM = "local_minimum"
    """The linearized constraints predict (almost) no decrease of the error along the
    Newton direction (``SolverOptions.min_predicted_decrease``): a local minimum of the
    error, with the residual nearly orthogonal to the range of the Jacobian."""
    INFEASIBLE = "infeasible"
    """No descent possible: the Newton step vanished (local minimum of the error, or every
    useful joint at a bound), Armijo backtracking failed, or the converged configuration
    is out of bounds."""


@dataclass(frozen=True)
class ProjectionResult:
    """Result of :meth:`Solver.solve`.

    Attributes:
        status: the outcome.
        q: the last iterate, shape ``(nq,)`` (the projection when ``status`` is SUCCESS).
        residual: worst residual row at ``q`` (inf norm).
        iterations: Newton steps taken.
    """

    status: ProjectionStatus
    q: np.ndarray
    residual: float
    iterations: int

    @property
    def success(self) -> bool:
        return self.status is ProjectionStatus.SUCCESS


class RightHandSide:
    """A parsed right-hand side of a :class:`Solver`: a frozen value.

    It names a leaf of the solver's constraints: one value per implicit row and one pose
    per explicit constraint. Made by :meth:`Solver.leaf` (the leaf through a
    configuration), :meth:`Solver.parse_rhs` (from the flat layout) or
    :attr:`Solver.right_hand_side`; every method of the solver that takes a right-hand side
    takes one as it is, without parsing or checks (:meth:`Solver.flatten_rhs` gives the
    flat layout back).

    Attributes:
        implicit: the implicit rows, read-only float array ``(m,)`` in priority order.
        explicit: one :class:`pinocchio.SE3` (``T_frame_object``) per explicit constraint,
            a tuple. Do not modify them.
        zero: whether every implicit row is 0.
    """

    __slots__ = ("explicit", "implicit", "zero")
    implicit: np.ndarray
    explicit: tuple[pin.SE3, ...]
    zero: bool

    def __init__(self, implicit: np.ndarray, explicit: Sequence[pin.SE3]):
        implicit = np.asarray(implicit, dtype=float)
        if implicit.flags.writeable:
            implicit = implicit.view()
            implicit.flags.writeable = False
        object.__setattr__(self, "implicit", implicit)
        object.__setattr__(self, "explicit", tuple(explicit))
        object.__setattr__(self, "zero", not bool(np.any(implicit)))

    def __setattr__(self, name, value):
        raise AttributeError(f"a RightHandSide is frozen (cannot set {name!r})")

    def __reduce__(self):  # copy and pickle through the constructor
        return (RightHandSide, (np.array(self.implicit), [pin.SE3(T) for T in self.explicit]))

    def __repr__(self) -> str:
        return f"RightHandSide({self.implicit.size} implicit rows, {len(self.explicit)} explicit poses)"


class _Progress:
    """What the stopping tests of one projection remember between iterations."""

    __slots__ = ("prev", "prev_sq", "slow")

    def __init__(self):
        self.prev = None       # previous squared error (one level) or (squares, worst rows)
        self.prev_sq = np.inf  # previous squared error, for the stall test
        self.slow = 0          # consecutive slow iterations


class Solver:
    """Newton-Raphson projector onto implicit constraints, with explicit substitution.

    Args:
        space: configuration space (its model is used for kinematics).
        constraints: implicit constraints.
        explicit: explicit constraints, substituted in order (an input of one may be the
            output of an earlier one). Outputs must be distinct.
        priorities: one integer per implicit constraint (default all 0); lower is solved
            first, higher levels in the kernel of the lower ones.
        options: :class:`SolverOptions`.

    The solver copies the right-hand sides of its constraints when built and owns them
    from then on (:attr:`rhs`, :meth:`set_rhs`, :meth:`set_rhs_from_configuration`); a
    right-hand side can also be passed per call to :meth:`solve`, flat or as a
    :class:`RightHandSide`. Its flat layout is the implicit rows in order, then 7 numbers
    ([x, y, z, qx, qy, qz, qw] of ``T_frame_object``) per explicit constraint
    (:meth:`rhs_layout`, :meth:`rows`).

    What the solver reads from its constraints is public: see the protocol in
    :mod:`foliation.constraints.functions` (functions), the attributes of
    :class:`~foliation.constraints.ImplicitConstraint` (comparison rows) and the hooks of
    :class:`~foliation.constraints.ExplicitPose`.

    Example:
        >>> solver = Solver(space, [ImplicitConstraint(Transformation(space, "ur5/tool0",
        ...                                                            offset1=T_target))])  # doctest: +SKIP
        >>> res = solver.solve(q0)  # doctest: +SKIP
        >>> res.success, res.iterations  # doctest: +SKIP
    """

    def __init__(self, space: ConfigurationSpace, constraints: Sequence[ImplicitConstraint] = (),
                 *, explicit: Sequence[ExplicitPose] = (), priorities: Sequence[int] | None = None,
                 options: SolverOptions | None = None):
        self.space = space
        self.model = space.model
        self.options = SolverOptions() if options is None else options
        constraints, explicit, priorities = self._checked_arguments(constraints, explicit, priorities)
        self.constraints: tuple[ImplicitConstraint, ...] = tuple(constraints)
        self.explicit: tuple[ExplicitPose, ...] = tuple(explicit)
        self.priorities = tuple(priorities)
        items, rhs = self._stack_rows(constraints, priorities)
        self._prepare_rhs(constraints, explicit, rhs)
        self._kin = any(f.needs_kinematics for f, _ in items)
        self._data = self.model.createData()
        self._V = np.zeros(self.m)
        self._J = np.zeros((self.m, space.nv))
        # (function, value rows view, Jacobian rows view)
        self._views = [(f, self._V[sl], self._J[sl]) for f, sl in items]
        live, frozen = self._prepare_frozen(items, explicit)
        self._prepare_tangent(items, live, frozen, explicit)
        self._live_views = [(f, self._V[sl], self._J[sl]) for f, sl in live]
        self._periodic_rows = [int(i) for i in np.nonzero(self._periodic)[0]]
        self.variables = np.zeros(space.nq, dtype=bool)
        """Configuration coordinates the constraints may depend on, bool ``(nq,)``: a path
        along which they stay fixed satisfies the constraints wherever its start does."""
        self._implicit_variables = np.zeros(space.nq, dtype=bool)
        for f, _ in items:
            self._implicit_variables |= f.variables
        self.variables |= self._implicit_variables
        for e in explicit:
            self.variables |= e.variables
        self._out_mask = np.zeros(space.nv, dtype=bool)
        for e in explicit:
            self._out_mask[e.v_slice] = True
        self._eye_m = np.eye(self.m)
        self._prepare_bounds()
        self._lam: dict[int, tuple[float, np.ndarray]] = {}

    # -- construction ---------------------------------------------------------------------
    def _checked_arguments(self, constraints, explicit, priorities) -> tuple[list, list, list[int]]:
        """The arguments as lists after checking them; raise :class:`ConstraintError`."""
        if not isinstance(self.options, SolverOptions):
            raise ConstraintError(f"options must be SolverOptions, got {type(self.options).__name__}")
        space = self.space
        constraints = list(constraints)
        explicit = list(explicit)
        for c in constraints:
            if not isinstance(c, ImplicitConstraint):
                raise ConstraintError(f"constraints must be ImplicitConstraint, got {type(c).__name__} "
                                      "(explicit constraints go in `explicit=`)")
            if c.function.space is not space and c.function.nv != space.nv:
                raise ConstraintError(f"constraint {c.name!r} is defined on another configuration space")
        for e in explicit:
            if not isinstance(e, ExplicitPose):
                raise ConstraintError(f"explicit constraints must be ExplicitPose, got {type(e).__name__}")
        outs = [e.joint.name for e in explicit]
        if len(set(outs)) != len(outs):
            raise ConstraintError(f"two explicit constraints set the same joint: {outs}")
        if priorities is None:
            priorities = [0] * len(constraints)
        priorities = [int(p) for p in priorities]
        if len(priorities) != len(constraints):
            raise ConstraintError(f"{len(priorities)} priorities for {len(constraints)} constraints")
        return constraints, explicit, priorities

    def _stack_rows(self, constraints, priorities) -> tuple[list, list]:
        """The stacked layout, in priority order: sets ``m``, the levels, the rows of each
        constraint and the comparison rows; returns the ``(function, rows)`` items and the
        right-hand sides in stacking order."""
        order = sorted(range(len(constraints)), key=lambda k: priorities[k])  # stable
        self._order = order
        items, levels, rhs, per, sup, inf = [], [], [], [], [], []
        r = 0
        self._constraint_rows: list[slice] = [slice(0, 0)] * len(constraints)
        for lvl in sorted(set(priorities)):
            start = r
            for k in order:
                if priorities[k] != lvl:
                    continue
                c = constraints[k]
                sl = slice(r, r + c.m)
                self._constraint_rows[k] = sl
                items.append((c.function, sl))
                rhs.append(c.rhs)
                per.append(c.periodic)
                sup.append(c.superior)
                inf.append(c.inferior)
                r += c.m
            levels.append(slice(start, r))
        self.m = r
        self._items = items
        self._levels = levels
        self._periodic = _cat(per, bool)
        self._sup = _cat(sup, bool)
        self._inf = _cat(inf, bool)
        self._any_periodic = bool(self._periodic.any())
        self._any_ineq = bool(self._sup.any() or self._inf.any())
        return items, rhs

    def _prepare_rhs(self, constraints, explicit, rhs) -> None:
        """The solver's right-hand side, and what a leaf's right-hand side reads from a
        configuration: the parameterizable rows with their functions, and the
        parameterizable explicit constraints."""
        self._param_rows = np.zeros(self.m, dtype=bool)
        for k, c in enumerate(constraints):
            if not c.constant_rhs:
                self._param_rows[self._constraint_rows[k]] = c.equality
        self._rhs = RightHandSide(_cat(rhs, float) if rhs else np.zeros(0),
                                  [e.T_frame_object for e in explicit])
        # (function, rows, equality rows, buffer) of the parameterizable constraints
        self._param_functions = []
        for k, c in enumerate(constraints):
            sl = self._constraint_rows[k]
            if not c.constant_rhs and self._param_rows[sl].any():
                self._param_functions.append((c.function, sl, self._param_rows[sl].copy(), np.zeros(c.m)))
        self._param_explicit = [i for i, e in enumerate(explicit) if not e.constant_rhs]

    def _prepare_frozen(self, items, explicit) -> tuple[list, list]:
        """Constraints on objects whose pose a constant explicit constraint sets (an
        inequality keeping a placed object inside its support polygon): the iterations
        cannot change them, their residual is computed once per right-hand side and their
        Jacobian rows are zero. Returns the live and the frozen ``(function, rows)``."""
        world_out = np.zeros(self.space.nq, dtype=bool)
        for e in explicit:
            if e.frame_id is None:
                world_out[e.q_slice] = True
        frozen = ([(f, sl) for f, sl in items if not (f.variables & ~world_out).any()]
                  if world_out.any() else [])
        live = [(f, sl) for f, sl in items if all(f is not g for g, _ in frozen)]
        self._frozen = [(f, self._V[sl]) for f, sl in frozen]
        self._frozen_rows = (np.concatenate([np.arange(sl.start, sl.stop) for _, sl in frozen])
                             if frozen else np.zeros(0, dtype=int))
        self._frozen_kin = any(f.needs_kinematics for f, _ in frozen)
        self._frozen_cache: tuple | None = None
        live_rows = np.ones(self.m, dtype=bool)
        live_rows[self._frozen_rows] = False
        self._live_ineq = bool((self._sup | self._inf)[live_rows].any())
        return live, frozen

    def _prepare_tangent(self, items, live, frozen, explicit) -> None:
        """Functions with a model-tangent Jacobian (``tangent_blocks``): one tangent
        conversion of the stacked Jacobian (over the union of their free joints) instead of
        one each; the frozen functions depend on fixed explicit outputs only, so the blocks
        of the live ones are those of all. Also the evaluation units (pose groups)."""
        self._stacked_tangent = bool(live) and all(f.tangent_blocks is not None for f, _ in live)
        stacked_all = bool(items) and all(f.tangent_blocks is not None for f, _ in items)
        blocks: dict[int, TangentBlock] = {}
        # columns of a constant explicit output (an object at a fixed pose) are zeroed by
        # the substitution: no need to convert them
        fixed = {e.q_slice.start for e in explicit if e.frame_id is None}
        if self._stacked_tangent:
            for f, _ in live:
                for b in f.tangent_blocks:
                    if b[1] not in fixed:
                        blocks.setdefault(b[1], b)
        self._tangent_blocks = [blocks[k] for k in sorted(blocks)]
        self._units = self._evaluation_units(items) if stacked_all and self._stacked_tangent else None
        self._live_units = (self._units if not frozen else
                            self._evaluation_units(live) if self._stacked_tangent else None)

    def _prepare_bounds(self) -> None:
        """Bounded vector coordinates (:attr:`JointInfo.q_vector
        <foliation.configuration.JointInfo.q_vector>`) with their tangent index, outputs of
        explicit constraints excepted."""
        q_coords: list[int] = []
        v_coords: list[int] = []
        for ji in self.space.joints:
            q_coords += range(ji.q_vector.start, ji.q_vector.stop)
            v_coords += range(ji.v_vector.start, ji.v_vector.stop)
        bq = np.array(q_coords, dtype=int)
        bv = np.array(v_coords, dtype=int)
        keep = ~self._out_mask[bv] if bv.size else np.zeros(0, dtype=bool)
        bq, bv = bq[keep], bv[keep]
        self._bv = bv
        # a contiguous run of coordinates is read through a view (cheaper than an index)
        self._bq: slice | np.ndarray
        if bq.size and np.array_equal(bq, np.arange(bq[0], bq[0] + bq.size)):
            self._bq = slice(int(bq[0]), int(bq[0]) + bq.size)
        else:
            self._bq = bq
        self._nb = int(bq.size)

    def _evaluation_units(self, items) -> list:
        """``(function, value rows, Jacobian rows, group)``: consecutive functions with the
        same :meth:`pose_key <foliation.constraints.DifferentiableFunction.pose_key>` (not
        ``None``: relative transformations between the same frames with the same offsets, a
        placement and its complement) form a group that computes their relative pose and
        its body Jacobian once; ``group`` is ``(members, C)``, the members' ``(function,
        value rows, coefficient rows)`` and their stacked ``(rows, 6)`` coefficients, or
        ``None``."""
        runs: list[tuple[tuple | None, list]] = []
        for f, sl in items:
            key = f.pose_key()
            if key is not None and runs and runs[-1][0] == key:
                runs[-1][1].append((f, sl))
            else:
                runs.append((key, [(f, sl)]))
        units: list[tuple] = []
        for _key, members in runs:
            f, sl = members[0]
            if len(members) == 1:
                units.append((f, self._V[sl], self._J[sl], None))
                continue
            rows = slice(sl.start, members[-1][1].stop)
            C = np.zeros((rows.stop - rows.start, 6))
            parts = [(g, self._V[s], C[s.start - rows.start:s.stop - rows.start]) for g, s in members]
            units.append((f, self._V[rows], self._J[rows], (parts, C)))
        return units

    # -- right-hand sides -----------------------------------------------------------------
    @property
    def rhs_size(self) -> int:
        """Size of the flat right-hand side: ``m`` implicit rows and 7 per explicit
        constraint."""
        return self.m + 7 * len(self.explicit)

    @property
    def rhs(self) -> np.ndarray:
        """Flat right-hand side, shape ``(rhs_size,)`` (a copy)."""
        return self.flatten_rhs(self._rhs)

    @property
    def right_hand_side(self) -> RightHandSide:
        """The solver's own right-hand side, as a frozen :class:`RightHandSide`."""
        return self._rhs

    def flatten_rhs(self, rhs: RightHandSide) -> np.ndarray:
        """The flat layout of a parsed right-hand side, shape ``(rhs_size,)`` (a new array):
        the implicit rows, then [x, y, z, qx, qy, qz, qw] per explicit constraint."""
        parts = [rhs.implicit] + [pin.SE3ToXYZQUAT(T) for T in rhs.explicit]
        return np.concatenate(parts) if parts else np.zeros(0)

    def parse_rhs(self, rhs) -> RightHandSide:
        """A right-hand side of this solver as a :class:`RightHandSide`: a flat vector
        (shape ``(rhs_size,)``) is checked and parsed, a :class:`RightHandSide` returned as
        it is.

        Raises:
            ConstraintError: wrong size, non-finite numbers, a non-zero ``EQUAL_TO_ZERO``
                row or a quaternion that is not normalized.
        """
        if isinstance(rhs, RightHandSide):
            return rhs
        r = np.asarray(rhs, dtype=float).reshape(-1)
        if r.shape != (self.rhs_size,) or not np.all(np.isfinite(r)):
            raise ConstraintError(f"right-hand side must be {self.rhs_size} finite numbers "
                                  f"({self.m} implicit rows + 7 per explicit constraint), "
                                  f"got shape {r.shape}")
        imp = r[:self.m].copy()
        for k, c in enumerate(self.constraints):
            sl = self._constraint_rows[k]
            c.check_rhs(imp[sl])
        Ts = []
        for i, e in enumerate(self.explicit):
            x = r[self.m + 7 * i:self.m + 7 * i + 7].copy()
            n = np.linalg.norm(x[3:])
            if abs(n - 1) > 1e-6:
                raise ConstraintError(f"right-hand side of {e.name!r}: quaternion norm {n:.6g}, expected 1")
            Ts.append(pin.XYZQUATToSE3(x))
        return RightHandSide(imp, Ts)

    def set_rhs(self, rhs) -> None:
        """Set every right-hand side from a flat vector (see the class doc for the layout)
        or a :class:`RightHandSide`.

        Raises:
            ConstraintError: wrong size, or a change of a constant right-hand side.
        """
        new = self.parse_rhs(rhs)
        fixed = ~self._param_rows
        if np.any(np.abs(new.implicit[fixed] - self._rhs.implicit[fixed]) > 0):
            raise ConstraintError("set_rhs changes the right-hand side of a constraint that is constant")
        for e, T0, T1 in zip(self.explicit, self._rhs.explicit, new.explicit, strict=True):
            if e.constant_rhs and not T0.isApprox(T1, 1e-12):
                raise ConstraintError(f"set_rhs changes the constant right-hand side of {e.name!r}")
        self._rhs = new

    def rows(self, k: int) -> slice:
        """The rows of implicit constraint ``k`` (its index in :attr:`constraints`) in the
        stacked residual, the stacked Jacobian and the flat right-hand side.

        Raises:
            IndexError: no constraint ``k``.
        """
        return self._constraint_rows[k]

    def rhs_layout(self) -> list[tuple[str, slice, bool]]:
        """Where each constraint's right-hand side lies in the flat layout:
        ``(name, slice, parameterizable)`` per implicit constraint (its rows) then per
        explicit one (its 7 numbers). A parameterizable constraint's right-hand side names a
        leaf: two transitions sharing a constraint share its leaf."""
        out = [(c.name, self._constraint_rows[k], not c.constant_rhs)
               for k, c in enumerate(self.constraints)]
        out += [(e.name, slice(self.m + 7 * i, self.m + 7 * i + 7), not e.constant_rhs)
                for i, e in enumerate(self.explicit)]
        return out

    def rhs_from_configuration(self, q: np.ndarray) -> np.ndarray:
        """Flat right-hand side of the leaf through ``q``: parameterizable rows get ``f(q)``,
        constant ones keep theirs; the rotations of parameterizable explicit poses are
        re-normalized (a configuration carrying the rounding of many integrations reads
        as a pose only up to it). Does not change the solver."""
        return self.flatten_rhs(self.leaf(q))

    def leaf(self, q: np.ndarray, *, checked: bool = True) -> RightHandSide:
        """The right-hand side of the leaf through ``q`` (see :meth:`rhs_from_configuration`)
        as a :class:`RightHandSide`, one forward kinematics for every constraint; the
        solver's own when no right-hand side is parameterizable. Does not change the
        solver.

        Args:
            q: configuration, shape ``(nq,)``.
            checked: ``False`` skips the checks of ``q`` (a float64 array known to be a
                configuration), for hot loops.

        Raises:
            ConfigurationError: ``checked`` and ``q`` is not a configuration.
        """
        if checked:
            q = self.space.check(q)
        base = self._rhs
        params = self._param_functions
        Ts: Sequence[pin.SE3] = base.explicit
        if not params and not self._param_explicit:
            return base
        data = self._data
        pin.framesForwardKinematics(self.model, data, q)
        imp = base.implicit
        if params:
            imp = imp.copy()
            for f, sl, eq, buf in params:
                f.compute_value(q, data, buf)
                imp[sl][eq] = buf[eq]
        if self._param_explicit:
            poses = list(Ts)
            for i in self._param_explicit:
                e = self.explicit[i]
                T = data.oMi[e.joint.id]
                if e.frame_id is not None:
                    T = data.oMf[e.frame_id].actInv(T)
                x = pin.SE3ToXYZQUAT(T)
                x[3:] /= np.linalg.norm(x[3:])
                poses[i] = pin.XYZQUATToSE3(x)
            Ts = poses
        return RightHandSide(imp, Ts)

    def set_rhs_from_configuration(self, q: np.ndarray) -> None:
        """Set the parameterizable right-hand sides from ``q`` (the leaf through ``q``)."""
        self._rhs = self.leaf(q)

    # -- evaluation -----------------------------------------------------------------------
    def _apply_explicit(self, q: np.ndarray, rhs: RightHandSide) -> None:
        model, data = self.model, self._data
        for e, T in zip(self.explicit, rhs.explicit, strict=True):
            if e.frame_id is not None:
                pin.forwardKinematics(model, data, q)
                pin.updateFramePlacement(model, data, e.frame_id)
            q[e.q_slice] = e.compute_output(data, T)

    def _frozen_values(self, q: np.ndarray, rhs: RightHandSide) -> np.ndarray:
        """Residual of the frozen rows (see ``__init__``) with the explicit outputs of
        ``rhs``, computed once per right-hand side."""
        c = self._frozen_cache
        if c is not None and c[0] is rhs:
            return c[1]
        q = q.copy()
        self._apply_explicit(q, rhs)
        if self._frozen_kin:
            pin.framesForwardKinematics(self.model, self._data, q)
        for f, v in self._frozen:
            f.compute_value(q, self._data, v)
        rows = self._frozen_rows
        vals = self._V[rows] - rhs.implicit[rows]
        for k, i in enumerate(rows.tolist()):
            x = float(vals[k])
            if self._periodic[i] and not -pi <= x < pi:
                x = (x + pi) % (2 * pi) - pi
            if (self._sup[i] and x > 0) or (self._inf[i] and x < 0):
                x = 0.0
            vals[k] = x
        self._frozen_cache = (rhs, vals)
        return vals

    def _evaluate(self, q: np.ndarray, rhs: RightHandSide, jacobian: bool, frozen: np.ndarray | None = None
                  ) -> np.ndarray:
        """Residual vector at ``q`` (outputs of explicit constraints already applied);
        with ``jacobian``, ``self._J`` holds the reduced Jacobian. Returns ``self._V``.
        ``frozen``: the residual of the frozen rows for ``rhs`` (:meth:`_frozen_values`),
        which are then not recomputed."""
        model, data = self.model, self._data
        V, J = self._V, self._J
        if frozen is not None:
            units, views = self._live_units, self._live_views
            if jacobian:
                J[self._frozen_rows] = 0.0
        else:
            units, views = self._units, self._views
        if jacobian:
            if self._kin or self.explicit:
                pin.computeJointJacobians(model, data, q)
                pin.updateFramePlacements(model, data)
            if units is not None:
                for f, v, jv, group in units:
                    if group is None:
                        f.compute_value_jacobian_model(q, data, v, jv)
                    else:
                        M = f.relative_pose(data)
                        for g, gv, gC in group[0]:
                            g.pose_rows(M, gv, gC)
                        np.matmul(group[1], f.body_jacobian(data, M), out=jv)
                if self._tangent_blocks:
                    to_space_tangent(J, q, self._tangent_blocks)
            else:
                for f, v, jv in views:
                    f.compute_value_jacobian(q, data, v, jv)
        else:
            if self._kin:
                pin.framesForwardKinematics(model, data, q)
            if units is not None:
                for f, v, _, group in units:
                    if group is None:
                        f.compute_value(q, data, v)
                    else:
                        M = f.relative_pose(data)
                        for g, gv, _ in group[0]:
                            g.pose_rows(M, gv, None)
            else:
                for f, v, _ in views:
                    f.compute_value(q, data, v)
        if not rhs.zero:
            V -= rhs.implicit
        for i in self._periodic_rows:
            x = float(V[i])
            if not -pi <= x < pi:
                V[i] = (x + pi) % (2 * pi) - pi
        if self._live_ineq if frozen is not None else self._any_ineq:
            inactive = (self._sup & (V > 0)) | (self._inf & (V < 0))
            V[inactive] = 0.0
            if jacobian:
                J[inactive] = 0.0
        if frozen is not None:
            V[self._frozen_rows] = frozen
        if jacobian and self.explicit and self.m:
            for e, T in zip(reversed(self.explicit), reversed(rhs.explicit), strict=True):
                Jg = e.compute_jacobian(q, data, T)
                if Jg is None:
                    J[:, e.v_slice] = 0.0
                else:
                    Jo = J[:, e.v_slice].copy()
                    J[:, e.v_slice] = 0.0
                    J += Jo @ Jg
        return V

    def _pinv_solve(self, A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
        """``(x, ||b - A x||^2)`` with ``x = A^+ b``, for a small ``A`` (rows x nv)."""
        if self.options.pseudo_inverse is PseudoInverse.DAMPED:
            H = A @ A.T
            lam, L = self._lambda_eye(H.shape[0])
            H += L
            _, y, info = _dposv(H, b, overwrite_a=1)
            if info != 0:
                return self._svd_solve(A, b)
            # A x = A A^T y = (H - lambda I) y = b - lambda y
            return A.T @ y, lam * lam * float(y @ y)
        return self._svd_solve(A, b)

    def _lambda_eye(self, n: int) -> tuple[float, np.ndarray]:
        """The damping used, ``lambda``, and ``lambda I`` (n x n)."""
        L = self._lam.get(n)
        if L is None:
            d = self.options.damping
            d = d if d > 0 else 1e-12
            L = self._lam[n] = (d, np.eye(n) * d)
        return L

    def _svd_solve(self, A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
        b2 = float(b @ b)
        u, s, vt, info = _dgesdd(A, full_matrices=0)
        if info != 0 or s.size == 0 or s[0] <= 0:
            return np.zeros(A.shape[1]), b2
        keep = s > max(self.options.rank_threshold, 1e-14) * s[0]
        c = u[:, keep].T @ b
        # A x = U_k U_k^T b: the residual is the part of b outside the range of U_k
        return vt[keep].T @ (c / s[keep]), max(b2 - float(c @ c), 0.0)

    def _pinv_matrix(self, A: np.ndarray) -> np.ndarray:
        """``A^+ A`` (nv x nv): the exact orthogonal projector onto the row space of ``A``
        (SVD with the rank threshold; a damped one would leak into the kernel)."""
        _u, s, vt, info = _dgesdd(A, full_matrices=0)
        if info != 0 or s.size == 0 or s[0] <= 0:
            return np.zeros((A.shape[1], A.shape[1]))
        keep = s > max(self.options.rank_threshold, 1e-10) * s[0]
        return vt[keep].T @ vt[keep]

    def _direction(self, J: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, float | None]:
        """``J^+ e`` with priority levels (the Newton step is ``-alpha`` times it), and
        ``||e - J dq||^2`` when it comes for free (one level), else ``None``."""
        levels = self._levels
        if len(levels) == 1:
            return self._pinv_solve(J, e)
        dq = np.zeros(J.shape[1])
        N = None
        last = len(levels) - 1
        for k, sl in enumerate(levels):
            Jk = J[sl]
            if Jk.shape[0] == 0:
                continue
            A = Jk if N is None else Jk @ N
            rk = e[sl] - Jk @ dq
            dq += self._pinv_solve(A, rk)[0]
            if k < last:
                P = self._pinv_matrix(A)
                N = (np.eye(J.shape[1]) - P) if N is None else N - P
        return dq, None

    def _saturated_direction(self, J: np.ndarray, e: np.ndarray, sat) -> tuple[np.ndarray, float | None]:
        """``J^+ e`` with the columns of coordinates that the step would push further out
        of their bounds zeroed (``sat``: from :meth:`_clamp`), and ``||e - J dq||^2`` when
        known (see :meth:`_direction`)."""
        dq, r2 = self._direction(J, e)
        if sat:
            d = dq.tolist()
            # the step is -alpha dq: at a lower bound (+1) dq > 0 pushes out, at an upper
            # bound (-1) dq < 0, at both (0, a locked coordinate) any dq
            cols = [j for j, side in sat if (d[j] > 0 if side > 0 else d[j] < 0 if side < 0 else d[j] != 0)]
            if cols:
                J[:, cols] = 0.0
                dq, r2 = self._direction(J, e)
                dq[cols] = 0.0
        return dq, r2

    def _level_sq(self, V: np.ndarray) -> list[float]:
        return [float(V[sl] @ V[sl]) for sl in self._levels]

    # -- public API -----------------------------------------------------------------------
    def solve(self, q0: np.ndarray, rhs=None, *, checked: bool = True) -> ProjectionResult:
        """Project ``q0`` onto the constraints.

        Args:
            q0: start configuration, shape ``(nq,)`` (not modified).
            rhs: right-hand side for this call only, flat (shape ``(rhs_size,)``) or a
                :class:`RightHandSide` (default: the solver's).
            checked: ``False`` skips the checks of ``q0`` (shape, finite numbers, unit
                quaternions), for hot loops on float64 arrays known to be
                configurations; a flat ``rhs`` is checked whatever ``checked``.

        Returns:
            A :class:`ProjectionResult` (never raises on non-convergence).

        Raises:
            ConfigurationError: ``q0`` has the wrong shape, NaN or unnormalized quaternions.
            ConstraintError: ``rhs`` has the wrong size.
        """
        q = np.array(self.space.check(q0, "start configuration") if checked else q0, dtype=float)
        r = self._rhs if rhs is None else self.parse_rhs(rhs)
        return self._solve(q, r)

    def _bounds(self):
        """Bounded vector coordinates (not outputs of explicit constraints), read from the
        space at each call, as :meth:`_clamp` takes them: q indices, tangent indices,
        lower and upper bounds; ``None`` if there are none."""
        if not self._nb:
            return None
        bq = self._bq
        return (bq, self._bv.tolist(), self.space.lower[bq].tolist(), self.space.upper[bq].tolist())

    @staticmethod
    def _clamp(q: np.ndarray, b) -> list[tuple[int, int]]:
        """Clamp in place. Returns the coordinates at a bound, ``(tangent index, side)``
        with side +1 at the lower bound, -1 at the upper one, 0 at both (empty list:
        none)."""
        bq, bv, lo, hi = b
        # a few coordinates: Python floats are cheaper than numpy reductions
        x = q[bq].tolist()
        sat = []
        for k, (v, low, high) in enumerate(zip(x, lo, hi, strict=True)):
            if v <= low:
                sat.append((bv[k], 0 if v >= high else 1))
                x[k] = min(low, high)
            elif v >= high:
                sat.append((bv[k], -1))
                x[k] = high
        if sat:
            q[bq] = x
        return sat

    def _solve(self, q: np.ndarray, rhs: RightHandSide) -> ProjectionResult:
        """The Newton iterations from ``q`` (modified in place), ``rhs`` parsed; former
        name of ``solve(q, rhs, checked=False)`` but for the copy of ``q``."""
        opts = self.options
        bounds = self._bounds()
        sat = self._clamp(q, bounds) if bounds is not None else None
        if not self.m:
            # explicit constraints only: substitution is the projection
            if self.explicit:
                self._apply_explicit(q, rhs)
            return self._final(q, 0.0, 0)
        ls = opts.line_search
        armijo = ls is LineSearch.ARMIJO
        alpha = opts.alpha_start if ls is LineSearch.INCREASING else opts.alpha
        check_increase = opts.stop_on_error_increase and not armijo
        progress = _Progress()
        evaluated = False  # the Armijo trial point was evaluated with its Jacobian
        it = 0
        fz = self._frozen_values(q, rhs) if self._frozen else None
        while True:
            if not evaluated:
                if self.explicit:
                    self._apply_explicit(q, rhs)
                e = self._evaluate(q, rhs, True, fz)
            evaluated = False
            stop, sq = self._stopping_test(q, e, it, progress, check_increase)
            if stop is not None:
                return stop
            dq, r2 = self._saturated_direction(self._J, e, sat)
            stop = self._descent_test(q, e, dq, r2, sq, it)
            if stop is not None:
                return stop
            it += 1
            if armijo:
                step = self._armijo_step(q, dq, sq, rhs, bounds, fz, it)
                if isinstance(step, ProjectionResult):
                    return step
                q, sat, e, evaluated = step
            else:
                q = self.space.integrate(q, dq * -alpha)
                sat = self._clamp(q, bounds) if bounds is not None else None
                if ls is LineSearch.INCREASING:
                    alpha = opts.alpha - opts.alpha_rate * (opts.alpha - alpha)

    def _stopping_test(self, q: np.ndarray, e: np.ndarray, it: int, progress: _Progress,
                       check_increase: bool) -> tuple[ProjectionResult | None, float]:
        """Convergence, stall, iteration budget and error increase at iterate ``it`` with
        residual ``e``: ``(result, squared error)``, ``result`` ``None`` to go on. The
        squared error of several priority levels is the sum of theirs."""
        opts = self.options
        thr = opts.error_threshold
        # ||e||_2 bounds ||e||_inf: one dot product decides most of the time
        sq = float(e @ e)
        if sq <= thr * thr:
            return self._final(q, float(np.abs(e).max()), it), sq
        err = float(np.abs(e).max()) if sq <= self.m * (thr * thr) else sqrt(sq / self.m)
        if err <= thr:
            return self._final(q, err, it), sq
        if opts.stall_iterations:
            if sq > opts.stall_ratio ** 2 * progress.prev_sq:
                progress.slow += 1
                if progress.slow >= opts.stall_iterations:
                    return ProjectionResult(ProjectionStatus.INFEASIBLE, q, float(np.abs(e).max()), it), sq
            else:
                progress.slow = 0
            progress.prev_sq = sq
        if it >= opts.max_iterations:
            return ProjectionResult(ProjectionStatus.MAX_ITERATIONS, q, float(np.abs(e).max()), it), sq
        prev = progress.prev
        if len(self._levels) > 1:
            level_sq = self._level_sq(e)
            if check_increase and prev is not None:
                for k in range(len(self._levels)):
                    if prev[1][k] > thr:
                        if level_sq[k] > prev[0][k]:
                            return ProjectionResult(ProjectionStatus.ERROR_INCREASED, q,
                                                    float(np.abs(e).max()), it), sq
                        break
            progress.prev = (level_sq, [float(np.abs(e[sl]).max(initial=0.0)) for sl in self._levels])
            return None, sum(level_sq)
        if check_increase and prev is not None and sq > prev:
            return ProjectionResult(ProjectionStatus.ERROR_INCREASED, q, float(np.abs(e).max()), it), sq
        progress.prev = sq
        return None, sq

    def _descent_test(self, q: np.ndarray, e: np.ndarray, dq: np.ndarray, r2: float | None, sq: float,
                      it: int) -> ProjectionResult | None:
        """``None`` if the direction ``dq`` is worth a step, else the result: a vanishing
        step (``INFEASIBLE``) or a predicted decrease below ``min_predicted_decrease``
        (``LOCAL_MINIMUM``)."""
        if not float(dq @ dq) > 1e-28:
            return ProjectionResult(ProjectionStatus.INFEASIBLE, q, float(np.abs(e).max()), it)
        min_decrease = self.options.min_predicted_decrease
        if min_decrease:
            # predicted decrease ||e||^2 - ||e - J dq||^2 (J: saturated columns zeroed,
            # as in dq); the residual of the linear model comes with dq on one level
            if r2 is None:
                Jd = self._J @ dq
                pred = 2.0 * float(e @ Jd) - float(Jd @ Jd)
            else:
                pred = sq - r2
            if pred < min_decrease * sq:
                return ProjectionResult(ProjectionStatus.LOCAL_MINIMUM, q, float(np.abs(e).max()), it)
        return None

    def _armijo_step(self, q: np.ndarray, dq: np.ndarray, sq: float, rhs: RightHandSide, bounds,
                     fz: np.ndarray | None, it: int):
        """Backtracking from the full step ``-dq``: ``(q, saturated, residual, evaluated
        with its Jacobian)`` at the accepted point, or the ``INFEASIBLE`` result."""
        opts = self.options
        a = 1.0
        while True:
            qt = self.space.integrate(q, dq * -a)
            sat_t = self._clamp(qt, bounds) if bounds is not None else None
            if self.explicit:
                self._apply_explicit(qt, rhs)
            # the full step is evaluated with its Jacobian (reused by the next iteration
            # when accepted, the common case near a solution); backtracked steps with
            # values only
            full = a == 1.0
            et = self._evaluate(qt, rhs, full, fz)
            if float(et @ et) <= (1.0 - 2.0 * opts.armijo_c * a) * sq:
                return qt, sat_t, et, full
            a *= 0.5
            if a < opts.armijo_min_alpha:
                # q has its explicit outputs applied: the residual is the rows'
                e = self._evaluate(q, rhs, False, fz)
                return ProjectionResult(ProjectionStatus.INFEASIBLE, q, float(np.abs(e).max()), it - 1)

    def _final(self, q: np.ndarray, err: float, it: int) -> ProjectionResult:
        if self.explicit and self.options.check_bounds and not self.space.within_bounds(q):
            return ProjectionResult(ProjectionStatus.INFEASIBLE, q, err, it)
        return ProjectionResult(ProjectionStatus.SUCCESS, q, err, it)

    def newton_step(self, q: np.ndarray, rhs=None, alpha: float | None = None, *,
                    checked: bool = True) -> tuple[np.ndarray, float]:
        """One Newton step from ``q`` (not modified): ``(q_next, error_at_q)``, ``q_next``
        with explicit outputs applied and clamped to the bounds (``q`` clamped, with its
        outputs applied, when it satisfies the constraints already). Used by the global
        path projector.

        Args:
            q: configuration, shape ``(nq,)``.
            rhs: flat or :class:`RightHandSide` (default: the solver's).
            alpha: step length (default: ``options.alpha``).
            checked: ``False`` skips the checks of ``q``, as in :meth:`solve`.
        """
        q = np.array(self.space.check(q) if checked else q, dtype=float)
        r = self._rhs if rhs is None else self.parse_rhs(rhs)
        return self._newton_step(q, r, self.options.alpha if alpha is None else alpha)

    def _newton_step(self, q: np.ndarray, rhs: RightHandSide, alpha: float) -> tuple[np.ndarray, float]:
        """:meth:`newton_step` from ``q`` (modified in place), ``rhs`` parsed (former name of
        ``newton_step(q, rhs, alpha, checked=False)`` but for the copy of ``q``)."""
        bounds = self._bounds()
        sat = self._clamp(q, bounds) if bounds is not None else None
        if self.explicit:
            self._apply_explicit(q, rhs)
        e = self._evaluate(q, rhs, True)
        err = float(np.abs(e).max()) if self.m else 0.0
        if err <= self.options.error_threshold:
            return q, err
        dq = self._saturated_direction(self._J, e, sat)[0]
        qn = self.space.integrate(q, -alpha * dq)
        if bounds is not None:
            self._clamp(qn, bounds)
        if self.explicit:
            self._apply_explicit(qn, rhs)
        return qn, err

    def residual(self, q: np.ndarray, rhs=None) -> np.ndarray:
        """Stacked residual of the implicit constraints at ``q`` (explicit outputs taken
        from ``q`` as they are), shape ``(m,)`` in priority order."""
        q = self.space.check(q)
        r = self._rhs if rhs is None else self.parse_rhs(rhs)
        return self._evaluate(np.array(q, dtype=float), r, False).copy()

    def error(self, q: np.ndarray, rhs=None, *, checked: bool = True) -> float:
        """Worst residual at ``q`` over implicit rows and explicit constraints (inf norm).

        ``checked=False`` skips the checks of ``q`` (shape, finite numbers, unit
        quaternions): for a float64 array known to be a configuration, such as an
        interpolation of checked configurations along a path."""
        if checked:
            q = self.space.check(q)
        r = self._rhs if rhs is None else self.parse_rhs(rhs)
        return self._worst_residual(np.array(q, dtype=float), r,
                                    list(zip(self.explicit, r.explicit, strict=True)), self.m > 0)

    def _worst_residual(self, q: np.ndarray, rhs: RightHandSide, explicit: list, implicit: bool) -> float:
        """Worst residual at ``q`` of the implicit rows (if ``implicit``) and of the explicit
        constraints ``explicit`` (``(constraint, pose)`` pairs)."""
        err = 0.0
        if implicit:
            err = float(np.abs(self._evaluate(q, rhs, False)).max())
        if explicit:
            data = self._data
            if not (implicit and self._kin):  # else _evaluate placed the frames
                pin.framesForwardKinematics(self.model, data, q)
            for e, T in explicit:
                err = max(err, float(np.abs(e.compute_residual(q, data, T)).max()))
        return err

    def satisfied_along(self, q0: np.ndarray, q1: np.ndarray, fractions, rhs: RightHandSide,
                        tol: float) -> bool:
        """Whether every configuration ``interpolate(q0, q1, u)``, ``u`` in ``fractions``,
        has its worst residual (as :meth:`error`) within ``tol``, for the right-hand side
        ``rhs``: the verification of a straight piece between two projected points.

        ``q0`` and ``q1`` are float64 configurations (not checked). A constraint none of
        whose variables (:attr:`variables` of its function, or of the explicit pose) differs
        between ``q0`` and ``q1`` keeps its value at ``q0`` along the piece and is not
        evaluated: the caller knows ``q0`` satisfies it (a projected point)."""
        moved = q0 != q1
        explicit = [(e, T) for e, T in zip(self.explicit, rhs.explicit, strict=True)
                    if (e.variables & moved).any()]
        implicit = self.m > 0 and bool((self._implicit_variables & moved).any())
        if not explicit and not implicit:
            return True
        interpolate = self.space.group.interpolate
        for u in fractions:
            if not self._worst_residual(interpolate(q0, q1, u), rhs, explicit, implicit) <= tol:
                return False
        return True

    def unsatisfied(self, q: np.ndarray, tol: float | None = None, rhs=None) -> list[tuple[str, float]]:
        """The constraints ``q`` violates by more than ``tol`` (default
        ``error_threshold``): ``(name, worst residual)`` per implicit constraint, then per
        explicit one (its output pose against the pose its inputs give), in order."""
        q = np.array(self.space.check(q), dtype=float)
        r = self._rhs if rhs is None else self.parse_rhs(rhs)
        tol = self.options.error_threshold if tol is None else tol
        out = []
        if self.m > 0:
            res = self._evaluate(q, r, False)
            for k, c in enumerate(self.constraints):
                sl = self._constraint_rows[k]
                worst = float(np.abs(res[sl]).max()) if sl.stop > sl.start else 0.0
                if not worst <= tol:
                    out.append((c.name, worst))
        if self.explicit:
            pin.framesForwardKinematics(self.model, self._data, q)
            for e, T in zip(self.explicit, r.explicit, strict=True):
                worst = float(np.abs(e.compute_residual(q, self._data, T)).max())
                if not worst <= tol:
                    out.append((e.name, worst))
        return out

    def is_satisfied(self, q: np.ndarray, tol: float | None = None, rhs=None) -> bool:
        """Whether ``q`` satisfies every constraint within ``tol`` (default:
        ``error_threshold``)."""
        return self.error(q, rhs) <= (self.options.error_threshold if tol is None else tol)

    def __repr__(self) -> str:
        return (f"Solver({len(self.constraints)} implicit ({self.m} rows, {len(self._levels)} levels), "
                f"{len(self.explicit)} explicit)")
