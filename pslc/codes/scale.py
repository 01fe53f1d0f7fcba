"""PSL461-462: streaming inference over partitions; PSL47x: the executor (local pool or Ray)."""

from __future__ import annotations

from pslc.codes import Code, Severity

E, W, I = Severity.ERROR, Severity.WARNING, Severity.INFO

CODES = (
    Code("PSL462", "not-partitioned", E, "streaming inference asked for, but the rules are not partitioned",
         what="`pslc infer --stream` grounds and solves one batch of partitions at a time. That is exact "
              "only when one variable stands at the same argument of every atom of every rule (the image "
              "`I` of the paper's model), so that no ground rule links two partitions. This error names "
              "the rule or atom that breaks it (with `--partition-by VAR`, the variable asked for).",
         why="A ground rule that crosses partitions would be cut, and the answer would not be the optimum.",
         example="1: Near(A, B, I) & Type(B, 'ped', I) >> Type(A, 'ped', J)   (J is not I)",
         instead="1: Near(A, B, I) & Type(B, 'ped', I) >> Type(A, 'ped', I)"),
    Code("PSL461", "stream-option-unsupported", E, "an option that streaming inference does not support",
         what="`--eval`/`--category` need every target and its truth at once; `--stream` never holds them.",
         why="Evaluating batch by batch and averaging would give other figures than the whole data set's.",
         instead="pslc infer --stream ... -o OUT && pslc evaluate OUT --truth DATA"),
    Code("PSL470", "ray-not-installed", E, "`--executor ray` without Ray installed",
         what="The Ray executor is an optional extra.",
         why="pslc's core stays light: Ray is imported only when `--executor ray` asks for it.",
         instead='pip install "pslc[ray]"'),
    Code("PSL471", "ray-unreachable", E, "the Ray cluster cannot be reached or started",
         what="`--executor ray` connects to `--address`, else to `RAY_ADDRESS`, else starts a local "
              "cluster; this error says which failed and why.",
         why="Nothing can be solved without a cluster; falling back silently would hide the mistake.",
         instead="ray start --head --num-cpus 2   # then: pslc infer ... --executor ray --address HOST:6379"),
)
