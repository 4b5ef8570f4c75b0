"""Regenerate the notebooks from the cells below: ``python notebooks/make_notebooks.py``.

The notebooks are kept without outputs; each reads its scale from the environment
variable ``EXPLAUTO_BIMANUAL_NOTEBOOK_SCALE`` ('tiny' for the test suite, 'quick'
by default, 'paper' for the paper's sizes).
"""

import os

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = os.path.dirname(os.path.abspath(__file__))

SETUP = '''import os
import numpy as np
import matplotlib.pyplot as plt
import explauto_bimanual  # repairs explauto for this Python/numpy and registers our classes

SCALE = os.environ.get("EXPLAUTO_BIMANUAL_NOTEBOOK_SCALE", "quick")
assert SCALE in ("tiny", "quick", "paper"), SCALE
def size(tiny, quick, paper):
    return {"tiny": tiny, "quick": quick, "paper": paper}[SCALE]
print("scale:", SCALE)'''

NOTEBOOKS = {
    "01_delta_maps.ipynb": [
        "# 1. Motor maps: absolute and delta (paper §2.1, §2.4.1, Fig. 4)\n\n"
        "Context Goal Babbling (Algorithm 1) learns the two-arm delta map "
        "f^Δm(m, Δm) = ⟨s0, s3, Δs0, Δs3⟩: with probability p_abs it reaches an absolute goal sampled from the "
        "reachability maps, otherwise it samples a delta goal Δs given the current context s from the "
        "discretized-progress interest model and inverts g^Δm(m, s, Δs). The absolute map f_abs(m) = ⟨s0, s3⟩ "
        "learned by plain goal babbling is the baseline of Fig. 4d.",
        SETUP,
        '''from explauto_bimanual.experiments import AbsoluteGoalBabbling, ContextGoalBabbling

n_delta, n_abs = size(40, 500, 2500), size(30, 300, 2500)
every = size(10, 25, 50)
cgb = ContextGoalBabbling("delta", random_state=0, eval_every=every, n_tests=size(3, 10, 20), error="norm")
cgb.run(n_delta)
agb = AbsoluteGoalBabbling(random_state=0, eval_every=every, n_tests=size(3, 10, 20))
agb.run(n_abs)
print("delta map tuples:", cgb.sm.size(), " absolute map tuples:", agb.sm.size())''',
        '''fig, axes = plt.subplots(1, 2, figsize=(11, 4))
agb.log.plot_learning_curve(axes[0])            # explauto's own plotting works on our logs
axes[0].set_title("Fig. 4d: absolute map, squared error")
x = cgb.log.eval_at
for key in ("eval_absolute", "eval_context", "eval_forward"):
    axes[1].plot(x, [np.mean(e) for e in cgb.log.logs[key]], label=key[5:])
axes[1].set_title("Fig. 4e: delta map (norm of the error)")
axes[1].legend()
plt.show()''',
        "The context goals the interest model chose and the per-cell learning progress:",
        '''progress = np.asarray(cgb.im.progress())
print("cells:", progress.size, " with progress:", int(np.count_nonzero(progress)))
goals = np.asarray(cgb.log.logs["choice"])
plt.figure(figsize=(4, 4))
plt.plot(goals[:, -4], goals[:, -3], ".", ms=3, label="Δs0 goals")
plt.plot(goals[:, -2], goals[:, -1], ".", ms=3, label="Δs3 goals")
plt.gca().set_aspect("equal")
plt.legend()
plt.show()''',
    ],
    "02_event_based_learning.ipynb": [
        "# 2. Event-based learning of the object maps and reachability maps (§2.5, Algorithm 2, Fig. 3)\n\n"
        "During object play (the arms reach the object from random directions at random object poses), every "
        "sensory event of a SIP s_i (speed up/down, touch/release) updates the two-SIP maps f_ij for each SIP "
        "s_j of its causal context, and three-SIP maps f_ijk, when their prediction error exceeds th_error; "
        "a Gaussian is added to the reachability map of each SIP involved.",
        SETUP,
        '''from explauto_bimanual.experiments import EventBasedLearning

n = size(40, 500, 6500)
ebl = EventBasedLearning("box", random_state=0, eval_every=max(1, n // 5), n_tests=size(30, 300, 500),
                         reacher_samples=size(2000, 6000, 6000), n_neighbors=3)
ebl.run(n)
print("events:", ebl.learner.n_events, " updates:", ebl.learner.n_updates)
sizes = ebl.learner.sizes()
print({k: v for k, v in sizes.items() if k.startswith("f_6_")})''',
        '''fig, axes = plt.subplots(1, 5, figsize=(16, 3.4))
ebl.learner.reach.plot(axes)
for ax in axes:
    ax.set_xlim(-3, 3)
    ax.set_ylim(-1, 3.5)
plt.suptitle("Fig. 3: reachability maps")
plt.show()''',
        '''zero = np.mean([np.sum(t[5] ** 2) for t in ebl.tests])
plt.plot(ebl.log.eval_at, [np.mean(e) for e in ebl.log.eval_errors], label="object maps")
plt.axhline(zero, color="0.5", ls="--", label="predicting no motion")
plt.xlabel("reaches")
plt.ylabel("held-out squared error of Δs_i")
plt.legend()
plt.show()''',
        "The learner can also *observe* any other experiment: attach it to a robot and it learns from whatever "
        "that robot does.",
        '''from explauto_bimanual.environments import BimanualTorso
from explauto_bimanual.experiments import EventLearner

robot = BimanualTorso(obj="circle", object_pose=(0.3, 1.2, 0.0))
observer = EventLearner(robot.sensor.n_sips, targets=(6, 7), random_state=0)
observer.attach(robot)
robot.goto([0.9, -0.6, -0.4, -0.9, 0.6, 0.4])
for _ in range(size(3, 8, 8)):
    robot.delta(np.random.default_rng(1).uniform(-1, 1, 6))
observer.detach()
print("events seen:", observer.n_events, observer.sizes())''',
    ],
    "03_affordance_gradients.ipynb": [
        "# 3. Affordance gradients (§2.7, §3.2, Figs. 5-6)\n\n"
        "An affordance gradient AG_ij reads a sensory map as a vector field around the object: for pushes from "
        "every direction, the predicted motion of the object centre s6 (arrows) and the certainty of each "
        "prediction (circles: distance to the nearest experience). The ground truth is obtained by snapshotting "
        "the world and executing the same pushes.",
        SETUP,
        '''from explauto_bimanual import affordances as A
from explauto_bimanual.environments import MobilePusher, make_object
from explauto_bimanual.experiments import EventLearner
from explauto_bimanual.experiments.event_based import pusher_play

pose = (0.0, 1.3, 0.0)
fig, axes = plt.subplots(1, 3, figsize=(13, 4.4))
for ax, obj in zip(axes, ("box", "circle", "triangle")):
    robot = MobilePusher(obj=obj)
    learner = EventLearner(3, targets=(1, 2), two_point=(1, 2), n_neighbors=3, random_state=0)
    pusher_play(robot, learner, size(60, 300, 1000), np.random.default_rng(0))
    f = learner.pairs[(1, 0)]
    ag = A.affordance_gradient(f, pose, radius=0.6)
    probe = A.probe_gradient(robot, pose, n_directions=size(8, 20, 20))
    agree = A.direction_agreement(A.predict_probes(f, probe).effect, probe.effect)
    A.plot_gradient(ax, ag, object_spec=make_object(obj), scale=2.0,
                    title="pusher, %s: %d tuples, agreement %.2f" % (obj, f.size(), agree))
plt.show()''',
        "The torso's hands learn the same kind of map during object play, restricted by the body (Fig. 5):",
        '''from explauto_bimanual.experiments import EventBasedLearning

ebl = EventBasedLearning("box", random_state=0, eval_every=0, n_tests=10, reacher_samples=size(2000, 6000, 6000),
                         n_neighbors=3)
ebl.run(size(40, 400, 2000))
fig, axes = plt.subplots(1, 2, figsize=(9, 4.4))
for ax, j in zip(axes, (0, 3)):
    f = ebl.learner.pairs.get((6, j))
    if f is not None and f.size():
        A.plot_gradient(ax, A.affordance_gradient(f, (0.0, 1.0, 0.0)), object_spec=make_object("box"), scale=2.0,
                        title="AG_6,%d (%d tuples)" % (j, f.size()))
plt.show()''',
        "Motor equivalence (§3.2.2): which actuators can produce a wanted object motion?",
        '''maps = {j: ebl.learner.pairs[(6, j)] for j in range(6) if (6, j) in ebl.learner.pairs}
for e in A.motor_equivalence(maps, (0.0, 1.0, 0.0), (0.15, 0.0), tolerance=0.1):
    print("s%d  error %.3f  achieves %s" % (e["actuator"], e["error"], e["achieves"]))''',
    ],
    "04_bimanual_peg_in_hole.ipynb": [
        "# 4. Bimanual affordances and the peg-in-hole task (§2.6, §3.3, Figs. 7-8)\n\n"
        "Behaviour-Based Babbling (Algorithm 3): a reactive reflex keeps both hands on the object; goals "
        "⟨Δs6, α⟩ are sampled given the object position; the bimanual map f(Δs0, Δs3, s6) = ⟨s6, Δs6, α⟩ is "
        "inverted for the hand movements, which the per-arm delta maps turn into joint commands.",
        SETUP,
        '''from explauto_bimanual import affordances as A, tasks
from explauto_bimanual.environments import make_object
from explauto_bimanual.experiments import BehaviorBasedBabbling

bbb = BehaviorBasedBabbling("box", pretrain_iterations=size(80, 1200, 2500), random_state=0,
                            eval_every=size(10, 50, 500), reacher_samples=size(2000, 6000, 6000))
bbb.run(size(20, 250, 5700))
print("bimanual map tuples:", bbb.bimanual.size())
plt.plot(bbb.log.eval_at, [np.mean(e) for e in bbb.log.logs["eval_angle"]])
plt.xlabel("goals")
plt.ylabel("angle between goal and object motion (rad)")
plt.show()''',
        '''xs, ys = np.meshgrid([-0.6, 0.0, 0.6], [0.9, 1.5])
positions = np.c_[xs.ravel(), ys.ravel()]
fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
for ax, goal, name in zip(axes, ((0.0, 0.15), (0.0, -0.15)), ("up", "down, toward the body")):
    A.plot_bimanual_gradient(ax, A.bimanual_gradient(bbb.bimanual, positions, goal), object_spec=make_object("box"),
                             title="Fig. 7: move the box " + name)
plt.show()''',
        '''pairs = tasks.random_targets(size(2, 10, 50), np.random.default_rng(0))
summary = tasks.evaluate_task(lambda s, t: tasks.peg_in_hole(bbb, s, t, max_actions=size(8, 40, 40)), pairs)
print("peg-in-hole success rate: %.2f over %d targets" % (summary["success_rate"], summary["n"]))
episode = tasks.peg_in_hole(bbb, *pairs[0], max_actions=size(8, 40, 40))
plt.plot(episode.path[:, 0], episode.path[:, 1], "o-", ms=3)
plt.plot(*episode.target[:2], "k*", ms=12)
plt.gca().set_aspect("equal")
plt.title("object path (Fig. 8)")
plt.show()''',
        ("The paper's greedy controller above is one of several (`explauto_bimanual.controllers`). "
         'The visually guided controller sees the object at every action, scores candidate hand moves with a k-NN '
         'forward model of the learned bimanual map and moves the hands by position control; the scripted one uses '
         'no map; the oracle looks one action ahead in the simulator (a baseline that uses the simulator, not the '
         'maps). None of them changes the learned maps.'),
        '''def success_rate(name, pairs):
    episodes = [tasks.peg_in_hole(bbb, s, t, controller=name, max_actions=size(8, 40, 40), random_state=0)
                for s, t in pairs]
    return float(np.mean([e.success for e in episodes]))

rates = {name: success_rate(name, pairs) for name in ("paper", "guided", "scripted")}
rates["oracle"] = success_rate("oracle", pairs[: size(1, 5, 10)])  # it simulates every candidate: fewer targets
print("peg-in-hole success rate by controller:", {k: round(v, 2) for k, v in rates.items()})
guided = tasks.peg_in_hole(bbb, *pairs[0], controller="guided", max_actions=size(8, 40, 40), random_state=0)
plt.plot(episode.path[:, 0], episode.path[:, 1], ".-", label="paper's greedy")
plt.plot(guided.path[:, 0], guided.path[:, 1], ".-", label="guided")
plt.plot(*pairs[0][1][:2], "k*", markersize=12, label="target")
plt.axis("equal")
plt.legend()
plt.title("the object's path, first target")
plt.show()''',
    ],
    "05_body_change.ipynb": [
        "# 5. A change of body: motor maps break, sensory maps hold (§2.1.3)\n\n"
        "Lengthen the forearm ('long_forearm' body). A delta motor map learned on the human body misses on the "
        "new body and must be relearned; the object maps relate SIPs to SIPs, so they stay valid.",
        SETUP,
        '''from explauto_bimanual.experiments import ContextGoalBabbling, EventBasedLearning

n = size(40, 400, 2500)
human = ContextGoalBabbling("delta", random_state=0, eval_every=0, n_tests=size(3, 10, 20), error="norm")
human.run(n)
long_body = ContextGoalBabbling("long_forearm_delta", random_state=1, eval_every=0, n_tests=size(3, 10, 20),
                                error="norm")
fresh = long_body.sm
long_body.sm = human.sm
transfer = np.mean(long_body.evaluate_all()["absolute"])
long_body.sm = fresh
long_body.run(n)
print("human map on human body:        %.3f" % np.mean(human.evaluate_all()["absolute"]))
print("human map on long-forearm body: %.3f" % transfer)
print("relearned on long-forearm body: %.3f" % np.mean(long_body.evaluate_all()["absolute"]))''',
        '''m = size(40, 300, 1500)
learned = EventBasedLearning("box", random_state=0, eval_every=0, n_tests=size(30, 300, 500), n_neighbors=3,
                             reacher_samples=size(2000, 6000, 6000))
learned.run(m)
other = EventBasedLearning("box", body="long_forearm", random_state=5, eval_every=0, n_tests=size(30, 300, 500),
                           reacher_samples=size(2000, 6000, 6000))
same = EventBasedLearning("box", random_state=5, eval_every=0, n_tests=size(30, 300, 500),
                          reacher_samples=size(2000, 6000, 6000))
print("object maps on human events:        %.4f" % np.mean(learned.learner.prediction_errors(same.tests)))
print("object maps on long-forearm events: %.4f" % np.mean(learned.learner.prediction_errors(other.tests)))''',
    ],
    "06_explauto_tutorial_motor_vs_goal.ipynb": [
        "# 6. Explauto's own tutorial on our robot: motor vs goal babbling\n\n"
        "Explauto's tutorial `comparing_motor_goal_stategies` shows that on its `simple_arm`, goal babbling "
        "(goals drawn uniformly in the sensory bounds, reached by inverting the learned model) learns the "
        "inverse model faster than motor babbling. Here is the same protocol, through explauto's API only "
        "(`make_settings`, `Experiment.from_settings`, the `random` interest model, the `nearest_neighbor` "
        "model), on `simple_arm` (the tutorial's `high_dimensional` arm) and on our torso's `'default'` "
        "configuration (both hands' positions from the six joint angles) and `'left_arm'` (one hand from three), "
        "over several seeds. Our configurations' sensory bounds are what each hand can "
        "reach (`sensory_bounds='measured'`, see `explauto_bimanual.environments.reach`); with the authors' "
        "much larger model bounds (`'authors'`) most uniformly drawn goals are out of reach.",
        SETUP,
        '''from explauto import Agent, Experiment
from explauto.environment import environments
from explauto.experiment import make_settings
from explauto.interest_model import interest_models
from explauto.sensorimotor_model import sensorimotor_models

n_iter, n_seeds, n_tests = size(30, 400, 400), size(2, 5, 10), size(5, 50, 50)
eval_at = sorted({max(1, n_iter // 8), n_iter // 4, n_iter // 2, n_iter})
CASES = [("simple_arm", "high_dimensional", None), ("bimanual_torso", "default", "measured"),
         ("bimanual_torso", "default", "authors"), ("bimanual_torso", "left_arm", "measured")]

def experiment(env_name, config, bounds, babbling):
    """Explauto's Experiment.from_settings; the 'authors' case swaps in that environment with the same agent."""
    settings = make_settings(env_name, babbling, "random", "nearest_neighbor", environment_config=config)
    if bounds != "authors":
        return Experiment.from_settings(settings)
    env_cls, configs, _ = environments[env_name]
    env = env_cls(**configs[config], sensory_bounds="authors")
    im_cls, im_confs = interest_models["random"]
    sm_cls, sm_confs = sensorimotor_models["nearest_neighbor"]
    expl, inf = (env.conf.m_dims, env.conf.s_dims) if babbling == "motor" else (env.conf.s_dims, env.conf.m_dims)
    agent = Agent.from_classes(im_cls, im_confs["default"], expl, sm_cls, sm_confs["default"], inf,
                               env.conf.m_mins, env.conf.m_maxs, env.conf.s_mins, env.conf.s_maxs)
    return Experiment(env, agent)

curves = {}
for env_name, config, bounds in CASES:
    testcases = environments[env_name][2](config, n_samples=n_tests)   # reachable test goals
    for babbling in ("motor", "goal"):
        runs = []
        for seed in range(n_seeds):
            np.random.seed(seed)  # explauto's stock models and interest models draw from numpy's global state
            xp = experiment(env_name, config, bounds, babbling)
            xp.evaluate_at(eval_at, testcases)
            xp.run()
            runs.append([np.mean(e) for e in xp.log.eval_errors])
        curves[(env_name, config, bounds, babbling)] = np.array(runs)
print("done:", len(curves), "curves of", n_seeds, "seeds")''',
        '''from scipy import stats

def mean_ci(values):
    """Mean and half width of the 95 % confidence interval (Student's t over seeds)."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return values.mean(), float("nan")
    return values.mean(), stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values))

fig, axes = plt.subplots(1, len(CASES), figsize=(3.6 * len(CASES), 3.4), sharey=False)
print("final mean test error (mean and 95 %% CI over %d seeds), %d iterations:" % (n_seeds, n_iter))
for ax, (env_name, config, bounds) in zip(axes, CASES):
    for babbling, color in (("motor", "tab:blue"), ("goal", "tab:red")):
        runs = curves[(env_name, config, bounds, babbling)]
        m = runs.mean(0)
        h = np.array([mean_ci(column)[1] for column in runs.T]) if len(runs) > 1 else 0 * m
        ax.plot(eval_at, m, color=color, label=babbling)
        ax.fill_between(eval_at, m - h, m + h, color=color, alpha=0.2)
        mean, half = mean_ci(runs[:, -1])
        print("  %-14s %-16s %-9s %-6s %.3f +- %.3f" % (env_name, config, bounds or "", babbling, mean, half))
    ax.set_title("%s %s%s" % (env_name, config, "" if bounds is None else " (%s bounds)" % bounds), fontsize=9)
    ax.set_xlabel("iterations")
    ax.legend()
axes[0].set_ylabel("mean distance to the test goals")
plt.tight_layout()
plt.show()''',
        "Why the bounds matter: the share of goals drawn uniformly in the sensory bounds that lie within 0.1 "
        "of an outcome the robot can produce (its reachable test goals stand in for the reachable set).",
        '''from explauto_bimanual.environments import BimanualTorsoEnvironment

reachable = environments["bimanual_torso"][2]("default", n_samples=size(200, 2000, 2000))
rng = np.random.default_rng(0)
for bounds in ("measured", "authors"):
    env = BimanualTorsoEnvironment(sensory_bounds=bounds)
    goals = rng.uniform(env.conf.s_mins, env.conf.s_maxs, (size(200, 2000, 2000), env.conf.s_ndims))
    near = [np.min(np.linalg.norm(reachable[:, :2] - g[:2], axis=1)) < 0.1 and
            np.min(np.linalg.norm(reachable[:, 2:] - g[2:], axis=1)) < 0.1 for g in goals]
    print("%-8s bounds: %4.1f %% of uniform goals have both hands within 0.1 of a reachable position"
          % (bounds, 100 * np.mean(near)))''',
        "What this shows (quick scale, 400 iterations, 5 seeds, run on 2026-12-15; mean test error and 95 % CI): "
        "on the tutorial's 7-joint `simple_arm` goal babbling wins, 0.129 ± 0.018 against 0.198 ± 0.030 for motor "
        "babbling, as in explauto's tutorial. On our torso it does not: both hands from six joints, motor 0.213 ± "
        "0.013, goal 0.305 ± 0.050 with the measured bounds and 0.380 ± 0.081 with the authors' bounds; one hand "
        "from three joints, motor 0.050 ± 0.006, goal 0.070 ± 0.024. Two reasons, both measured here: each arm has "
        "three joints for a 2-D hand position, so uniform motor babbling already covers its reach (goal babbling "
        "pays in redundant motor spaces, like the 7-joint arm); and a hand's reach is a curved band that fills "
        "only part of its bounding box, so even with the measured bounds most goals drawn uniformly in the box "
        "are out of reach (13 % of them have both hands within 0.1 of a reachable position, 0.8 % with the "
        "authors' bounds). The measured bounds narrow the gap (0.380 → 0.305); the paper's own answer to the "
        "second reason is its reachability maps (notebook 02), which sample goals where the hands can go.",
    ],
}


def _compiles(text):
    try:
        compile(text, "<cell>", "exec")
    except SyntaxError:
        return False
    return True


_CODE_LINE = ("import ", "from ", "def ", "for ", "print(", "fig, ")


def build():
    for name, cells in NOTEBOOKS.items():
        nb = new_notebook()
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        for c in cells:
            is_code = not c.startswith("#") and _compiles(c)
            if not is_code and any(line.startswith(_CODE_LINE) for line in c.splitlines()):
                compile(c, "<%s cell>" % name, "exec")  # a code cell with a syntax error: say where
            nb.cells.append(new_code_cell(c) if is_code else new_markdown_cell(c))
        nbformat.write(nb, os.path.join(HERE, name))


if __name__ == "__main__":
    build()
