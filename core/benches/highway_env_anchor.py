#!/usr/bin/env python3
"""highway-env anchor for core/benches/sim.rs (issue 3).

Measures, on one core, the configuration of research/pilco-sim-anchors.md section 7:
highway-v0 with 1 other vehicle on 2 lanes, ContinuousAction, 10 Hz simulation and policy,
no rendering, constant action, reset time included; and the raw kinematics
`Vehicle.step(dt)` alone. Prints the rates and a line of environment variables for the Rust
benchmark, e.g.

    eval "$(python3 core/benches/highway_env_anchor.py --export)"
    cargo bench -p consim-core --bench sim

Needs `pip install highway-env` (gymnasium, numpy).
"""
import statistics
import sys
import time


def env_rate(seconds=2.0):
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers the environments)

    env = gym.make(
        "highway-v0",
        config={
            "lanes_count": 2,
            "vehicles_count": 1,
            "action": {"type": "ContinuousAction"},
            "simulation_frequency": 10,
            "policy_frequency": 10,
            "duration": 15,
        },
    )
    env.reset(seed=0)
    action = [0.1, 0.0]
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(action)
        n += 1
        if term or trunc:
            env.reset()
    return n / (time.perf_counter() - t0)


def raw_rate(seconds=1.0):
    from highway_env.road.road import Road, RoadNetwork
    from highway_env.vehicle.kinematics import Vehicle

    road = Road(RoadNetwork.straight_road_network(2), np_random=None)
    v = Vehicle(road, [0.0, 0.0], 0.0, 10.0)
    v.act({"steering": 0.05, "acceleration": 0.2})
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(1000):
            v.step(0.1)
        n += 1000
    return n / (time.perf_counter() - t0)


def main():
    envs = sorted(env_rate() for _ in range(3))
    raws = sorted(raw_rate() for _ in range(3))
    env, raw = statistics.median(envs), statistics.median(raws)
    if "--export" in sys.argv:
        print(f"export HIGHWAY_ENV_STEPS_PER_S={env:.1f} HIGHWAY_ENV_VEHICLE_STEPS_PER_S={raw:.0f}")
    else:
        print(f"highway-env env.step (2 lanes, 1 NPC, 10 Hz): {env:.1f} steps/s (runs {envs})")
        print(f"highway-env Vehicle.step (2-lane road):       {raw:.0f} calls/s (runs {raws})")


if __name__ == "__main__":
    main()
