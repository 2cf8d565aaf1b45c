"""Beyond the dissertation: epsilon-greedy tabular Q-learning trained offline, then frozen.

The literal chapter-5 supervisor learns online, from a zero table, in every run
(docs/learning.md, R7).  This example trains the same tabular agents (states and actions
of rl1a/rl2, one table per controller, each agent seeing only its own generator) offline
over a few hundred episodes of random faults (``synergrid.envs.ScenarioDistribution``:
operating condition 1 or 2, clearing 0.19-0.23 s, reclosed or not), with epsilon-greedy
exploration and the textbook update (R2).  Every batch of ``--batch`` episodes shares one
fault draw and runs as one batched simulation, each element exploring on its own; the
tables learn from every element's transitions.  The frozen greedy tables are then
compared with the literal online supervisor and with the fixed Table 5.2 gains on the
three chapter-5 scenarios (ITAE of eq. 5.34 over generators 2 and 3).

Run from the repository root:  python examples/offline_qlearning.py [--batches 20]
(8.5 minutes measured on a 2-core machine shared with other work, load about 7; not part of
``make test``).  Results are in docs/learning.md, "Example beyond the dissertation".
"""

from __future__ import annotations

import argparse

import numpy as np

from synergrid.analysis.objectives import itae
from synergrid.envs.core import EnvConfig, Plant, ScenarioDistribution
from synergrid.learning import SampledRun, SupervisorConfig, rules, run_supervised
from synergrid.simulate import load_scenario, simulate
from synergrid.studies.rl_supervisor import SCENARIOS
from synergrid.studies.demo import SYNERGETIC_DT, scenario_path

AGENTS = ("syn2", "syn3")


def train(batches: int, batch: int, epsilon: float, seed: int, t_end: float, dt: float):
    """Shared tables (agent -> (6, 6)) after ``batches`` x ``batch`` episodes."""
    rng = np.random.default_rng(seed)
    dist = ScenarioDistribution(t_end=t_end, dt=dt, clearing=(0.09, 0.13))
    plant = Plant(EnvConfig(distribution=dist))
    c = SupervisorConfig(textbook=True)
    Q = {k: np.zeros((rules.N_STATES, rules.N_ACTIONS)) for k in AGENTS}
    for n in range(batches):
        oc, scenario = dist.draw(rng)
        run = SampledRun(plant.system(oc, batch), scenario, AGENTS, record="window")
        lam, K = run.lam0.copy(), run.K0.copy()
        prev = {k: None for k in AGENTS}
        while True:
            run.advance()
            alive = run.alive
            for a, key in enumerate(AGENTS):
                J = run.J(a)
                s = rules.state_of(np.where(np.isfinite(J), J, 1e9))
                r = c.reward_scale * np.where(np.isfinite(J), np.abs(J), 1e3)
                if prev[key] is not None:                    # textbook update per element
                    s0, j0, live0 = prev[key]
                    for b in np.flatnonzero(live0):
                        target = r[b] + c.discount * Q[key][s[b] - 1, :5].max()
                        q = Q[key]
                        q[s0[b] - 1, j0[b] - 1] += c.rate * (target - q[s0[b] - 1, j0[b] - 1])
                if not run.at_sample:
                    continue
                greedy = rules.greedy(np.broadcast_to(Q[key], (batch, 6, 6)), s)
                explore = rng.random(batch) < epsilon
                j = np.where(explore, rng.integers(1, 6, batch), greedy)
                j = np.where((J > c.gate) & alive, j, rules.HOLD)
                z = np.where(np.isfinite(run.window(a).dPe), np.abs(run.window(a).dPe), 0.0)
                lam[:, a], K[:, a] = rules.apply_action(j, lam[:, a], K[:, a], run.lam0[:, a],
                                                        run.K0[:, a], z, clamp=True)
                run.set_gains(a, lam[:, a], K[:, a])
                prev[key] = (np.where(j == rules.HOLD, rules.HOLD, s), j, alive & (j != rules.HOLD))
            if run.at_end:
                break
        print(f"batch {n + 1}/{batches}: {scenario.name}; alive at the end "
              f"{int(run.alive.sum())}/{batch}")
    return Q


def evaluate(Q: dict, plant_model: str = "one_axis") -> list[dict]:
    from synergrid.dynamics import build
    from synergrid.learning.plant import operating_condition, table52_controllers

    rows = []
    for name, (file, oc2) in SCENARIOS.items():
        case = operating_condition("oc2" if oc2 else "oc1")
        system = build(case, controllers=table52_controllers(),
                       models={int(n): plant_model for n in case.mac_con.number})
        sc = load_scenario(scenario_path(file)).with_dt(SYNERGETIC_DT)
        runs = {"fixed Table 5.2": simulate(system, sc, method="rk4"),
                "literal online RL": run_supervised(system, sc).result,
                "offline-trained, frozen": run_supervised(
                    system, sc, q0=Q, config=SupervisorConfig(learn=False, clamp=True)).result}
        for label, r in runs.items():
            rows.append({"scenario": name, "controller": label, "status": str(r.status[0]),
                         "ITAE_5.34": float(itae(r, t_final=None, machines=[2, 3], case=case)[0])})
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batches", type=int, default=20)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--epsilon", type=float, default=0.2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--t-end", type=float, default=5.0)
    p.add_argument("--dt", type=float, default=2e-4)
    args = p.parse_args()
    Q = train(args.batches, args.batch, args.epsilon, args.seed, args.t_end, args.dt)
    for key, q in Q.items():
        greedy = [int(j) for j in np.argmax(q[:5, :5], axis=1) + 1]
        print(f"{key}: greedy action per state 1-5: {greedy}")
    for row in evaluate(Q):
        print(f"{row['scenario']:<7} {row['controller']:<26} ITAE {row['ITAE_5.34']:>12.5g}  "
              f"{row['status']}")


if __name__ == "__main__":
    main()
