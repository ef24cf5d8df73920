r"""An expected-free-energy planner, ``efe`` (our variant, not the paper's).

The paper's agent moves toward the cell of least *variational* free energy inside its
current footprint (Section 8): it looks only at what it sees now. An active-inference
agent that plans chooses the policy of least *expected* free energy ``G`` of the
observations it would make. Here a policy is a displacement ``u`` of the waypoint: one
of ``K`` candidate headings ``h_k`` (default 16) flown at each of the step fractions
``f`` (default 1, 1/2, 1/4 of the waypoint step), or hovering (``u = 0``, fraction 0).
Flying it puts the nadir at ``x_u = x + u`` (clipped to the map) at the next waypoint,
and the sensor would then observe the predicted footprint ``D_u``: the cells within the
sensor radius ``r`` of ``x_u``.

Derivation
----------
Per cell ``c`` the hidden state is ``theta_c in {T, F}`` (a target / empty) and the
outcome is ``o_c in {1, 0}`` (detected / not). The agent's belief is its generative
model, the fused evidence map ``(m_t, m_f)``.

*State transitions.* Targets move, so a cell's state is not fixed between two looks.
We model it as a Markov chain with a constant hazard: at every tick, with probability
``lambda = 1 / T`` (``memory_ticks``), the cell's state is redrawn and what was seen of
it says nothing any more. Evidence gathered at the tick ``l_c`` the cell was last
observed therefore still holds at the tick ``n + 1`` of the policy's observation with
probability ``alpha_c = exp(-tau_c / T)``, ``tau_c = n + 1 - l_c`` (``l_c = 0`` for a
cell never observed: its only evidence is ``m_t`` diffused in from detections nearby,
which no look of its own confirmed, so it is discounted by the whole mission time). In
belief-function terms this
is Shafer's discounting with reliability ``alpha_c``: the predictive masses are
``alpha_c m_t`` and ``alpha_c m_f``, the rest uncommitted, so the belief relaxes toward
the vacuous one with the time since the cell was seen. The predictive probability of a
target is the pignistic one (eq. 25) of the discounted masses,

.. math::

    p_c = \tfrac12 \big(1 + \alpha_c (m_{t,c} - m_{f,c})\big).

The map's own diffusion (eq. 12-13) does not play this part: it fades ``m_f`` only at
the edges of the observed land, so without the transition model a cell seen once is
worth almost nothing ever after, however long ago it was seen. The default
``T = r / cell_m`` ticks is the time the fastest target the map can follow (one cell per
tick, see :mod:`uavsim.planner.aif`) needs to come from outside a footprint to its nadir, i.e.
after which a footprint observed empty may hold a target again; it was set before the
tuning runs, from this argument (100 ticks, 20 s, in the paper scenarios).

*Sensor model.* The score profile of the footprint: a target at ground distance ``d``
from the nadir is detected with probability ``w(d) = exp(-d^2 / (2 r^2))`` (the shape of
the scores, ``sigma = r``; no false detections, so ``P(o=1 | F) = 0``). Cells are
independent given the policy, so ``G`` is a sum over cells. With a preference
``p~(o)`` over outcomes, the standard decomposition (Friston et al. 2015; Parr &
Friston 2019) is

.. math::

    G_u = \sum_{c \in D_u} \Big(
          - \underbrace{E_{q(o_c|\pi_u)}\, D_{KL}[q(\theta_c|o_c) \,\|\, q(\theta_c)]}
            _{\text{epistemic value } = I(\theta_c; o_c)}
          - \underbrace{E_{q(o_c|\pi_u)} \ln \tilde p(o_c)}_{\text{pragmatic value}}
          \Big).

The expected KL divergence between posterior and prior beliefs is the mutual
information between state and outcome. With ``P(o=1) = p w``,

.. math::

    I(\theta_c; o_c) = H_b(p_c w) - p_c H_b(w), \qquad
    H_b(x) = -x \ln x - (1-x) \ln(1-x),

since ``H(o | F) = 0`` and ``H(o | T) = H_b(w)``. It is largest (``ln 2`` at
``w = 1``) where the belief is vacuous (``p = 1/2``) and falls where repeated negative
evidence has driven ``m_f`` up; through ``alpha_c`` it grows again with the time since
the cell was seen, so it pulls the agent to unexplored land and to land it has not seen
for long, and it makes a cell seen at the last tick worth little (but not nothing:
``tau = 1``, ``alpha = exp(-1/T)``).

The preference for seeing targets is ``ln p~(o=1) - ln p~(o=0) = c`` nats
(``target_preference``). Its expectation needs the probability of a detection; using
the pignistic ``p`` would make unexplored land (``p = 1/2``) as attractive as a
confirmed target, so we take the evidence-backed lower probability, the (discounted)
belief ``Bel(T) = alpha m_t``: the pragmatic value is ``c * sum_c alpha_c m_t,c w_c``
(up to a constant), the expected number of confirmed detections weighted by ``c``. The
default is ``c = 45`` nats. It was first set to 4 nats (a confirmed target cell worth
about six vacuous cells of ``ln 2``), but a footprint holds thousands of cells, so the
targets then weighed nothing against the epistemic sum: on the scenario families'
tuning missions (seeds 1001-1003) target hold did not move between ``c = 4`` and 16;
it tripled at 200 and the idleness grew by half. 45 is a middle that keeps the
idleness near the cyclic patrol's there; it was tuned on those seeds only, never on the
evaluation seeds. Hence

.. math::

    G_u = -\sum_{c \in D_u} \big[H_b(p_c w_{uc}) - p_c H_b(w_{uc})\big]
          - c \sum_{c \in D_u} \alpha_c m_{t,c}\, w_{uc},

and the agent flies to ``x + argmin_u G_u``. Ties (e.g. a vacuous map, where one step
cannot tell the policies apart) go to the longest step, then to the heading closest to
the current one, so an agent with nothing to choose between keeps flying on. Hovering
keeps the current heading. The step fractions (a halving ladder 1, 1/2, 1/4, and 0)
were chosen before the tuning runs, not tuned: they let the agent slow down or stop
(the vehicles brake to stop at their waypoints, so the waypoint distance also sets the
speed) at a cost of ``3 K + 1`` policies instead of ``K``.

Several agents share the map, so ``G`` is that of the team's joint policy. Outcomes of
one cell seen by several agents are independent given the state, so a target there is
detected with ``W = 1 - prod_a (1 - w_a)``. Agents choose in turn (agent order, each
tick): agent ``k`` scores its policies by their *marginal* contribution to the team's
``G``, the others being where they have just chosen to go (agents before ``k``) or
where they are (agents after ``k``, i.e. as if they hovered), with combined detection
probability ``w_o``: epistemic ``I(p, 1 - (1 - w_o)(1 - w)) - I(p, w_o)`` and pragmatic
``c alpha m_t [(1 - (1 - w_o)(1 - w)) - w_o] = c alpha m_t w (1 - w_o)``. Land and
targets that a team-mate will see anyway are worth little, which spreads the team out.
With one agent (``w_o = 0``) this is the single-agent ``G`` above.

The hover and short-step policies matter when the team already covers the land: the
land an agent alone sees is worth its (small, ``tau = 1``) information gain, while the
land it would move into is a team-mate's and worth nearly nothing at the margin, so
holding a covering arrangement is then the policy of least ``G``; moving a full step
would only open gaps.

A policy whose straight step passes within ``params.min_separation_m`` of another
agent's current position is ruled out (``G = +inf``; an impossible outcome has infinite
surprise), so agents do not fly through each other; for hovering, the step is the
current position. Waypoint deconfliction alone keeps the *waypoints* apart, not the
paths to them, and the swarm's vehicles collide in mid-air without this. When every
policy is ruled out, the agent takes one that keeps farthest from the others.

*Horizon.* The policies look one step ahead, so land farther than a step and a radius
away pulls the agent not at all: alone, ``G`` keeps an agent sweeping the land around it
(the information gain of land seen once is still near ``ln 2``, since one look gives at
most ``m_f = 0.3``) and it leaves the far corners of a wide map unseen for the whole
mission. The horizon term adds the value of what lies beyond: per candidate *goal* ``g``
of a coarse lattice (spacing ``r / 4``), the staleness of the land a footprint at ``g``
would see, ``V(g) = sum_c (1 - exp(-tau_c / T_h))`` (``1`` for land never seen;
``T_h`` = ``horizon_memory_s``, the state-transition model with a longer time
constant, so that the value keeps growing with the time since the land was seen, as
the idleness does), times this agent's share of it (a soft nearest-agent split over the
team, ``exp(-d_self / L) / sum_a exp(-d_a / L)``, which spreads the team out), and
discounted by the distance from the policy's nadir, ``exp(-d(x_u, g) / L)`` with
``L = horizon_fraction * r``: ``G_u -= lambda max_g V(g) exp(-d(x_u, g) / L)``
(``lambda`` = ``horizon_weight``). It is the value of the best next footprint after this
one, discounted by the way there, i.e. a one-goal estimate of the later steps' epistemic
value. ``lambda = 0.5``, ``L = 2 r``, ``T_h = 60 s`` were tuned on the tuning missions
of the families (seeds 1001-1006, never the evaluation seeds): against the one-step
rule the mean idleness fell by 10-20 %, to about that of the cyclic patrol;
``lambda = 0.3`` kept more target hold but idled 11-13 % more than the cyclic patrol on
``patrol-wide``, ``lambda = 1`` idled least but its target hold fell to the baselines'
(the horizon then outweighs the preference for targets). A sum over all goals instead
of the best one pulls the agent to the centroid of the value and parks it there (tried
and discarded).
With ``horizon_density`` (on by default; off, the sum above) ``V(g)`` is instead the mean staleness
of the map's land in the footprint at ``g`` times a whole footprint's samples, so that a
footprint over the map's edge is not worth less for its part off the map
(:mod:`uavsim.planner.efe.horizon`).

*Occlusion.* A cell hidden from the camera (under a building or canopy, or in the
shadow of one) yields no observation, whatever the policy: its information value is
never collected, and a planner blind to that is pulled toward it for ever (on an
``urban`` mission the agent parked beside a building for most of the mission). So the
predicted detection probability of a cell is ``v_c w``, with ``v_c`` the probability
that the cell is visible from a footprint over it: 0 under the footprint of an occluder
the scene declares (:attr:`uavsim.planner.protocol.PlannerView.occluders`), elsewhere learned
from the observations, ``v_c = (n_seen + 1) / (n_seen + n_hidden + 1)``, where
``n_seen`` and ``n_hidden`` count the ticks at which the cell was inside a footprint
disc and observed or not (a cell never inside a footprint has ``v = 1``, a cell hidden
at every look loses its value as ``1 / (n + 1)``). The learned part needs no
declaration, so it also covers occluders a scene does not list; it ignores from where a
cell was looked at (a cell beside a building, hidden from one side only, gets a value
between). ``occlusion = false`` restores ``v = 1``.

Numerics: the epistemic sum runs on a square lattice of about a tenth of ``r`` through
each policy's nadir, cut to the footprint disc (each sample reads the map at its cell
and stands for the cells around it, so both sums are in nats per cell). Every policy is
thus scored on the same disc of samples: a lattice fixed on the map would count a
varying number of samples inside each disc, a bias of the order of a per cent between
policies, as large as the differences between hovering and moving over freshly seen
land. The pragmatic sum runs at full resolution but only over the few cells with
``m_t > 1e-4`` (the map is sparse in ``m_t``). The last-seen tick of every cell is kept
by the evidence map (:attr:`uavsim.planner.evidence_map.EvidenceMap.last_seen`). Team-mates
farther than ``2 r`` plus a step cannot share a footprint and are left out. Cost per
agent and tick: ``O(P (1 + n_near) (r / lattice)^2 + P n_{m_t})`` with ``P = 3 K + 1``
policies by default and ``n_near`` the team-mates within reach.

The package, one concept per module: the options (:mod:`.options`), the per-cell terms
(:mod:`.terms`), the learned visibility (:mod:`.visibility`), the one-step footprint
scores (:mod:`.footprint`), the horizon term (:mod:`.horizon`), the optional habit
(:mod:`.habit`) and idleness budget (:mod:`.budget`), the compiled kernels
beside their numpy oracles (:mod:`.kernels`, loaded by :mod:`.compiled`), what a tick's
scores share (:mod:`.context`) and the planner that chooses (:mod:`.planner`).

Pure numpy (and numba kernels); no PyBullet.
"""

from __future__ import annotations

from uavsim.planner.efe.options import EfeOptions
from uavsim.planner.efe.planner import EfePlanner
from uavsim.planner.efe.terms import binary_entropy, information_gain, retention

__all__ = ["EfeOptions", "EfePlanner", "binary_entropy", "information_gain", "retention"]
