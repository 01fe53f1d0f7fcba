"""PSL7xx: weight learning and evaluation (PSL701-PSL729), the torch MAP layer
(PSL730-PSL739; PSL750 onwards are kept free for experiments)."""

from __future__ import annotations

from pslc.codes import Code, Severity

E, W, I = Severity.ERROR, Severity.WARNING, Severity.INFO

CODES = (
    Code("PSL701", "nothing-to-learn-from", E, "weight learning on a model or data without target atoms",
         what="Reports `pslc learn` (or `pslc.learn.learn`) on data that gives no targets for any open "
              "predicate the rules use, or on a model whose predicates are all closed.",
         why="Learning fits the weights so that the MAP state of the targets matches their truth; "
             "without targets there is nothing to fit. The reference learns nothing and writes the "
             "weights back unchanged.",
         example="data/ holds only *_obs.tsv files",
         instead="data/ holds istype_targets.tsv and istype_truth.tsv as well"),
    Code("PSL702", "no-truth", E, "targets without any truth value",
         what="Reports learning data whose targets have no truth (`<pred>_truth.tsv`, or `truth` "
              "in the config's learn split).",
         why="The reference warns only that every target is latent and then learns from nothing.",
         example="istype_targets.tsv but no istype_truth.tsv",
         instead="istype_truth.tsv: o00\tped\timg0000\t1"),
    Code("PSL703", "truth-out-of-range", E, "truth values outside [0, 1]",
         what="Reports truth values below 0 or above 1.",
         why="Soft truth values are in [0, 1]; anything else cannot be the value of an atom.",
         example="o00\tped\timg0000\t2", instead="o00\tped\timg0000\t1"),
    Code("PSL704", "no-weighted-rules", E, "a model whose rules are all hard",
         what="Reports weight learning on a model with no weighted rule.",
         why="Only weights are learned; hard rules have none.",
         example="ISTYPE(O, +C, I) = 1 .", instead="1.0: HASCOLOR(O, 'red', I) >> ISTYPE(O, 'tr_sign', I) ^2"),
    Code("PSL705", "no-ground-rules", E, "no weighted rule has a ground rule over the data",
         what="Reports learning data over which no weighted rule grounds.",
         why="A rule without ground rules gives no signal about its weight.",
         example="the data's constants never meet the rules' constants ('Ped' vs 'ped')",
         instead="use the constants the rules use"),
    Code("PSL706", "latent-targets", W, "some targets have no truth value",
         what="Reports targets without truth during learning. They are treated as latent "
              "variables: the learners infer them with the labelled targets fixed to their truth "
              "(the reference's latent inference).",
         why="Usually the truth files are incomplete by mistake.",
         example="3000 targets, 2990 truth rows", instead="a truth row for every target"),
    Code("PSL707", "fast-solver-unavailable", E, "the warm-started learning solver does not apply",
         what="Reports `solver='fast'` for a program whose hard constraints are not bounds and "
              "disjoint sums, or that has linear hinges with a kink.",
         why="The warm-started projected Newton solver needs that structure; `auto` falls back to "
             "Clarabel instead.",
         example="LearnConfig(solver='fast') with a hard rule A(X) & B(X) >> C(X) .",
         instead="LearnConfig(solver='auto')"),
    Code("PSL708", "truth-breaks-constraints", W, "the truth contradicts a hard sum constraint",
         what="Reports truth values of a block of atoms whose sum breaks a hard sum constraint "
              "(for example two classes both 1 under `ISTYPE(O, +C, I) = 1 .`). Those atoms are "
              "not fixed during latent inference.",
         why="The truth should be a feasible state of the model.",
         example="o00 ped 1 and o00 tr_sign 1", instead="a one-hot truth per object"),
    Code("PSL709", "latent-inference-failed", E, "latent inference has no solution",
         what="Reports that fixing the labelled targets to their truth makes the hard constraints "
              "infeasible.",
         why="The truth must satisfy the hard rules for learning to compare it with MAP states.",
         example="truth that breaks `ISTYPE(O, +C, I) = 1 .`", instead="a truth consistent with the hard rules"),
    Code("PSL710", "sampled-mple-unsupported", E, "sampled pseudo-likelihood on a block it cannot sample",
         what="Reports `mple_blocks='sampled'` for a sum constraint over atoms with other bounds "
              "than [0, 1] or a sum above 1.",
         why="The reference's sampler draws from the unit simplex only.",
         example="mple_blocks='sampled' with `A(X) + B(X) = 2 .`", instead="mple_blocks='edges'"),
    Code("PSL711", "mple-needs-blocks", E, "pseudo-likelihood on hard constraints of another shape",
         what="Reports MPLE on a model whose hard constraints are not bounds and disjoint sums.",
         why="The reference's constraint blocker has the same restriction: pseudo-likelihood "
             "conditionals are over one atom or one block.",
         example="a hard rule `A(X) & B(X) >> C(X) .`", instead="--method mle"),
    Code("PSL712", "output-exists", E, "the learned rule file would overwrite an existing file",
         what="Reports `pslc learn -o FILE` when FILE exists.",
         why="A rule file is hand-written work; it is replaced only when asked (`--force`).",
         example="pslc learn m.psl --data d -o m-learned.psl   (m-learned.psl exists)",
         instead="pslc learn m.psl --data d -o m-learned.psl --force"),
    Code("PSL713", "would-overwrite-input", E, "the learned rule file is the input rule file",
         what="Reports `-o` naming the input rule file without `--in-place`.",
         why="The input is never overwritten by accident.",
         example="pslc learn m.psl --data d -o m.psl", instead="pslc learn m.psl --data d --in-place"),
    Code("PSL714", "rewrite-check-failed", E, "the rewritten rule file does not read back as the same rules",
         what="Reports that the rule file with the learned weights, parsed again, does not give the "
              "same rules with the learned weights. Nothing is written.",
         why="Only the weight tokens may change; anything else would be a bug in pslc.",
         example="(an internal check)", instead="(report it)"),
    Code("PSL715", "discarded-by-the-data", I, "a rule whose learned weight is negligible",
         what="Notes each rule whose learned weight is below `discard_ratio` (1e-3) times the "
              "largest learned weight.",
         why="The paper read weights that fell to ~1e-5 as the data rejecting the rule: it hardly "
             "changes the MAP state and can usually be removed.",
         example="3.2E-5: INTERSECTIONBEHIND(O1, 'bckgr', I) >> ISTYPE(O1, 'ped', I) ^2",
         instead="remove the rule, or check the data it relies on"),
    Code("PSL716", "learning-not-converged", I, "learning stopped at its step limit",
         what="Notes that the learner used all its steps without meeting its convergence test.",
         why="MLE and MPLE take a fixed number of steps in the reference too; more steps "
             "(`--steps`) may change the weights further.",
         example="--method mle (25 steps)", instead="--method mle --steps 200"),
    Code("PSL719", "learning-diverged", E, "the learned weights are not a usable result",
         what="Refuses to write learned weights that are NaN or infinite, above 1e12, or all driven to "
              "(nearly) zero: what a far too large step size gives.",
         why="Such weights break the MAP solve's precision or make every rule meaningless; writing "
             "them with exit 0 would hide the failure.",
         example="pslc learn model.psl --data d -o l.psl --method mle --step-size 1e300",
         instead="pslc learn model.psl --data d -o l.psl --method mle"),
    Code("PSL723", "step-size-too-large", E, "a step size no step of the learner can take meaningfully",
         what="Refuses a `--step-size` (LearnConfig.step_size) before learning where one step would "
              "overshoot every weight the learner can represent: above 1e12 for `mle`/`mple` (a unit "
              "gradient moves a weight past the largest usable weight), above ln(1e12) = 27.6 for the "
              "bilevel learners (their first step moves the weights' log-ratios by the step size, and "
              "the simplex's floor of 1e-12 bounds log-ratios by 27.6); for `perceptron`, a step whose "
              "move in log-ratios exceeds 27.6 at the gradient it meets, when it meets it.",
         why="Such a step jumps onto a corner of the simplex (every weight but one at the floor) or to "
             "weights around 1e299: a result that looks legal and means nothing.",
         example="pslc learn model.psl --data d -o l.psl --method perceptron --step-size 1e300",
         instead="pslc learn model.psl --data d -o l.psl --method perceptron --step-size 0.5"),
    Code("PSL720", "bad-category", E, "a `--category` that is not PRED:ARG or names no target",
         what="Reports a category spec that does not parse, names a predicate without targets or "
              "predictions, or an argument index outside the predicate's arity.",
         why="Categorical accuracy needs the predicate and which argument is the category.",
         example="--category ISTYPE", instead="--category ISTYPE:1"),
    Code("PSL721", "nothing-to-evaluate", E, "predictions and truth have no atom in common",
         what="Reports evaluation where no predicted atom has a truth value.",
         why="Every metric would be empty; usually the truth names other constants or predicates.",
         example="pslc eval out/ --truth other-data/", instead="the truth of the same data"),
    Code("PSL722", "bad-predictions", E, "predictions that cannot be read",
         what="Reports a predictions folder or file that does not exist, holds no `.tsv`/`.txt` "
              "file, or has a line whose last column is not a number.",
         why="Predictions are the arguments and then the value, tab-separated, one file per "
             "predicate (`pslc infer` writes them so).",
         example="ISTYPE.tsv: o00\tped\timg0000", instead="ISTYPE.tsv: o00\tped\timg0000\t0.83"),
    # pslc.torch (the differentiable MAP layer)
    Code("PSL730", "bad-layer-input", E, "a MAP layer's input that is not a closed predicate with observations",
         what="Reports `MAPLayer(compiled, NAME)` where NAME is not a predicate of the rules, has "
              "target atoms (it is open), has no observed atoms in the data, or lists one atom twice.",
         why="The layer's input values replace the observed values of one closed predicate; its "
             "observed atoms fix which values there are and their order.",
         example="MAPLayer(compiled, \"ISTYPE\")", instead="MAPLayer(compiled, \"PRIOR\")"),
    Code("PSL731", "layer-input-unlisted", E, "the layer's input predicate has atoms the data does not list",
         what="Reports a rule that uses atoms of the input predicate which the data leaves out "
              "(closed-world 0 in a negated literal, a head or a sum), found by comparing the "
              "layer's program at the data's values with the data's grounding.",
         why="The layer grounds the input's listed atoms once; an unlisted atom would stay 0 for "
             "every input, silently unlike the grounding of data that lists it.",
         example="1.0: ~P(X) >> T(X) ^2   with P listed for some X only",
         instead="list every atom of P the rules reach, with value 0 where it is false"),
    Code("PSL732", "bad-layer-call", E, "a MAP layer called with values of the wrong shape or range",
         what="Reports input values or weights of the wrong shape, NaN or infinite values, "
              "negative weights or a negative proximal coefficient.",
         why="The layer's program has one input per observed atom and one weight per weighted "
             "rule; a negative weight makes the MAP problem non-convex.",
         example="layer(torch.zeros(3))", instead="layer(torch.zeros(layer.n_inputs))"),
)

# pslc experiment (re-exported by pslc.experiment.codes)
EXPERIMENT_CODES = (
    Code("PSL750", "invalid-experiment-config", E,
         "an experiment configuration file is unreadable, not YAML, or has a bad key or value",
         what="`pslc experiment CONFIG.yaml` validates the file against the experiment's "
              "configuration (`pslc docs experiment`); the message names the first offending "
              "key, the notes the others.",
         example="error[PSL750]: invalid experiment configuration: network.train.widht: "
                 "unknown key\n  --> configs/mine.yaml",
         instead="network:\n  train:\n    width: 0.5"),
    Code("PSL751", "network-classes-mismatch", E,
         "the network's classes are not the 13 grouped classes the experiment reads",
         what="A checkpoint given as `network.checkpoint` must predict the 13 group13 classes "
              "(pslc.scenes.classes.NAMES) in that order: the network scores and features "
              "read pedestrian, traffic sign, traffic signal, road, sidewalk, ground, "
              "building and nature from its output.",
         example="error[PSL751]: the network's classes ['road', 'car'] are not the 13 "
                 "group13 classes"),
)

CODES += EXPERIMENT_CODES
