"""PSL4xx: data files, configs and the object database (PSL401-PSL429), and grounding
(PSL430 onwards, kept free for the grounder).

Every data diagnostic carries ``path`` and ``line`` (and ``column`` where one field
is at fault) and a ``help:`` line; :mod:`pslc.data.load` collects up to 20 of them
per file before it raises one :class:`~pslc.errors.DataError`.
"""

from __future__ import annotations

from pslc.codes import Code, Severity

E, W, I = Severity.ERROR, Severity.WARNING, Severity.INFO

CODES = (
    Code("PSL401", "invalid-config", E,
         "a runtime config, `.data` file or schema that cannot be parsed or has the wrong shape",
         what="Reports a PSL 2.4 runtime config (JSON or YAML), a PSL 2.3 `.data` file or a schema "
              "file that is not valid JSON/YAML/TOML (with the line of the syntax error), or whose "
              "values have the wrong type: `predicates` that is not a mapping, a section that is "
              "neither a list nor a split object, an arity that is not a positive integer, a "
              "`types` list whose length disagrees with the arity, a predicate neither `open` nor "
              "`closed` in a `.data` file. The config's lenient JSON is accepted: `//`, `/* */` and "
              "`#` comments, trailing commas, single quotes, leading zeros and `+` signs.",
         why="The reference stops at the first such problem with a Jackson or SnakeYAML stack "
             "trace; nothing is loaded.",
         example='{"predicates": {"Knows/2": {"observations": "knows_obs.tsv"}}}',
         instead='{"predicates": {"Knows/2": {"observations": ["knows_obs.tsv"]}}}'),
    Code("PSL402", "unknown-config-key", E, "a key the reference does not accept",
         what="Reports an unknown top-level key (a `.data` file allows `predicates`, "
              "`observations`, `targets`, `truth`; a runtime config `rules`, `predicates`, "
              "`options`, `learn`, `infer`, `validation`), an unknown predicate property, or a "
              "split other than `all`, `learn`, `validation`, `infer`.",
         why="The reference rejects the file (`Unrecognized field`, `Unknown split type`); a "
             "misspelt key would otherwise silently drop data, e.g. `target:` loads no targets.",
         example="predicates:\n  Knows/2: open\ntarget:\n  Knows: knows_targets.txt",
         instead="predicates:\n  Knows/2: open\ntargets:\n  Knows: knows_targets.txt"),
    Code("PSL403", "missing-data-file", E, "a data file, rule file or data folder that does not exist",
         what="Reports a path named by a config or `.data` file (relative paths are resolved "
              "against the folder of that file) that does not exist, a data folder holding no "
              "`<pred>_obs|_targets|_truth` file, or a `load_database` source that is not there.",
         why="The reference throws `Non-existant path found in data for predicate ...` without "
             "saying which config line named it.",
         example='"observations": ["data/knows_obs.tsv"]   (config in configs/, data in ../data/)',
         instead='"observations": ["../data/knows_obs.tsv"]'),
    Code("PSL404", "unreadable-data-file", E, "a data file that cannot be read as UTF-8 text",
         what="Reports a data or config file that is a folder, cannot be opened (permissions), "
              "holds NUL bytes (a binary file: an image, a compressed or spreadsheet file), or is "
              "not valid UTF-8 (with the line and column of the first bad byte).",
         why="Constants are compared as text; a file in another encoding would give constants that "
             "never match the rule constants, and a binary file gives garbage atoms.",
         example="knows_obs.tsv saved as Latin-1 by a spreadsheet: `Jos\\xe9\\tAna`",
         instead="re-save the file as UTF-8 (`iconv -f latin1 -t utf-8`), tab-separated"),
    Code("PSL405", "empty-data-file", W, "a data file that holds no rows",
         what="Reports a data file that is empty or holds only blank lines.",
         why="It loads nothing, which is rarely meant; an empty targets file still makes its "
             "predicate open (in a runtime config), so every atom a rule reaches is then missing.",
         example="knows_targets.tsv: 0 bytes (an export that failed)",
         instead="knows_targets.tsv: one atom per line, `alice<TAB>bob`"),
    Code("PSL406", "wrong-column-count", E, "a row with the wrong number of columns",
         what="A row holds the predicate's arguments and, optionally, a last column with the "
              "truth value. As in the reference, whether a file has the value column is decided "
              "by its first non-empty line (more columns than the arity: a value); every other "
              "row must have the same number of columns, and the first must have `arity` or "
              "`arity + 1`. Inline config rows must also have `arity` or `arity + 1` elements.",
         why="The reference either throws deep in its loader or reads a shifted row, e.g. the "
             "value of one atom as the argument of another.",
         example="Knows/2 obs:\nalice\tbob\t0.9\ncarol\t0.4",
         instead="alice\tbob\t0.9\ncarol\tdave\t0.4"),
    Code("PSL407", "columns-not-tab-separated", E, "columns separated by spaces or commas instead of tabs",
         what="Reports a row that has the wrong number of tab-separated columns but the right "
              "number when split on spaces (or commas): an editor that turned tabs into spaces, "
              "or a CSV file. Constants may contain spaces, so only rows whose count is wrong are "
              "reported.",
         why="The reference splits on tabs only; `alice bob 0.9` is one constant to it.",
         example="alice bob 0.9", instead="alice\tbob\t0.9"),
    Code("PSL408", "non-numeric-value", E, "a truth value that is not a number",
         what="Reports a last (value) column that does not parse as a number, such as a header "
              "line or a `yes`/`true` flag, with its line and column.",
         why="The reference fails with a `NumberFormatException` and no file name.",
         example="person1\tperson2\tknows\nalice\tbob\t1.0", instead="alice\tbob\t1.0"),
    Code("PSL409", "value-out-of-range", E, "a truth value outside [0, 1]",
         what="Reports a value below 0, above 1, NaN or infinite. Soft truth values are in "
              "[0, 1]; a target's value (its initial value) is checked too.",
         why="The reference rejects such values; a value like `5` (a rating, a count) needs "
             "scaling first.",
         example="alice\tbob\t5", instead="alice\tbob\t1.0"),
    Code("PSL410", "conflicting-values", E, "the same atom twice with different values",
         what="Reports an atom listed twice in the observations (or twice in the truth, or twice "
              "as a target with two initial values) with different values, in one file or across "
              "files of the same predicate, naming both lines.",
         why="Which value wins is an accident of load order in the reference (its database "
             "keeps one row). The same atom twice with the same value is harmless (PSL411).",
         example="alice\tbob\t0.9\n...\nalice\tbob\t0.2", instead="alice\tbob\t0.9"),
    Code("PSL411", "duplicate-atom", I, "the same atom listed more than once with the same value",
         what="Counts atoms repeated with the same value in the same partition of a predicate; "
              "the repeats are ignored (grounding sees each atom once).",
         why="Usually the output of a join that produced duplicate rows; nothing changes.",
         example="alice\tbob\t0.9\nalice\tbob\t0.9", instead="alice\tbob\t0.9"),
    Code("PSL412", "observed-and-target", E, "an atom that is both observed and a target",
         what="Reports an atom that is listed in a predicate's observations and in its targets "
              "(in the same learn/infer split), naming both lines.",
         why="The reference accepts this silently (its issue #226) and then treats the atom as "
             "observed or as free depending on the query, so the answer depends on internals. An "
             "atom is either evidence or something to infer.",
         example="Knows obs: alice\tbob\t1.0\nKnows targets: alice\tbob",
         instead="remove `alice<TAB>bob` from one of the two files"),
    Code("PSL413", "targets-for-closed-predicate", E, "targets for a predicate declared closed",
         what="Reports a targets file for a predicate that a `.data` file declares `closed` (or "
              "that the model's schema declares `open = false`).",
         why="A closed predicate has no random variables; the reference fails while inserting "
             "the rows or ignores them, depending on the version.",
         example="predicates:\n  Knows/2: closed\ntargets:\n  Knows: knows_targets.txt",
         instead="predicates:\n  Knows/2: open\ntargets:\n  Knows: knows_targets.txt"),
    Code("PSL414", "undeclared-data-predicate", E, "data for a predicate that is not declared",
         what="Reports a data file for a predicate that the `.data` file's `predicates` section, "
              "or the model (when loading a folder or Python data for a model), does not know. "
              "The message names the file; a close name is suggested.",
         why="A misspelt file name (`knws_obs.tsv`) would otherwise load nothing for the rules' "
             "predicate, and every atom of it would silently be 0.",
         example="knws_obs.tsv   (the rules use KNOWS)", instead="knows_obs.tsv"),
    Code("PSL415", "data-arity-mismatch", E, "a predicate's arity disagrees between sources, or is unknown",
         what="Reports a config whose `Name/N`, `arity` and `types` disagree, data declared with "
              "an arity other than the model's, or a predicate whose arity cannot be found (no "
              "`/N`, no model, no row).",
         why="The reference throws `Arity mismatch on predicate` or `Bad or missing arity`.",
         example='"Knows/3": {...}   (the rules use Knows(A, B))', instead='"Knows/2": {...}'),
    Code("PSL416", "missing-target", E, "an open atom that a rule needs is not a target",
         what="Reported by the grounder: a ground rule reaches an atom of an open predicate that "
              "is neither observed nor listed in the targets. The message names the atom, the "
              "rule (by line) and the predicate's targets. `check_targets_cover` reports, as a "
              "warning, an open predicate that a rule uses but that has no targets at all.",
         why="The reference throws `PersistedAtomManagementException: Found one or more "
             "RandomVariableAtoms (target ground atom) that were not explicitly specified in the "
             "targets` deep in grounding, without the rule. Every reachable open atom must be a "
             "target (or observed).",
         example="targets: ISTYPE(o1, ped, img0) only; rule: DISTANCE(O1, O2, I) & ISTYPE(O2, "
                 "'ped', I) >> ISTYPE(O1, 'ped', I) reaches ISTYPE(o2, ped, img0)",
         instead="list every ISTYPE(o, c, i) a rule can reach in istype_targets.tsv"),
    Code("PSL417", "empty-argument", E, "an empty argument column",
         what="Reports a row with an empty argument (two tabs in a row, or an empty string in an "
              "inline row).",
         why="An empty constant is almost always a missing value in an export; the reference "
             "would load it as the constant `''`.",
         example="alice\t\t0.9", instead="alice\tbob\t0.9"),
    Code("PSL418", "inferred-arity", I, "a predicate's arity was taken from its first data row",
         what="Without `Name/N` in the config and without a model, the arity comes from the first "
              "non-empty line: a targets file's column count, a truth file's count minus one, an "
              "observations file's count minus one when its last column is a number in [0, 1].",
         why="The guess is ambiguous for observations (is `1<TAB>0` one argument and a value?).",
         example="load_database('data/')   (no model)",
         instead="load_database('data/', model=model), or `Knows/2` in the config"),
    Code("PSL419", "unused-data-predicate", I, "data for a predicate that no rule uses",
         what="Reports a predicate that a config declares and gives data, but that the model "
              "passed to `load_database` does not have.",
         why="Harmless (the reference ignores it) but often a sign of a renamed predicate."),
    Code("PSL420", "ignored-data-file", I, "a file in a data folder that is not a data file",
         what="Reports a `.tsv`, `.txt` or `.csv` file in a data folder whose name does not end "
              "in `_obs`, `_observations`, `_targets`, `_target` or `_truth`.",
         why="It is not loaded; a typo in the suffix would silently drop data.",
         example="knows_obs_v2.tsv", instead="knows_obs.tsv"),
    Code("PSL421", "unsupported-predicate", E, "a functional or model predicate",
         what="Reports a predicate with `function`, `model` or `implementation`: the reference's "
              "external functions (Java classes) and supporting models.",
         why="pslc cannot run Java code; the predicate has no values.",
         example='"Similar/2": {"function": "org.example.NameSimilarity"}',
         instead='"Similar/2": {"observations": ["similar_obs.tsv"]}   (precomputed values)'),
    Code("PSL422", "too-many-data-errors", I, "more errors in a file than are shown",
         what="After 20 errors in one file, the rest are counted in this one diagnostic.",
         why="The first few errors of a file usually share one cause."),
    Code("PSL450", "too-many-groundings", E, "a rule would ground to more rules than the limit",
         what="Before and while grounding, each rule's ground count is estimated from the data "
              "(a join-size estimate); above `max_ground_rules` the rule is refused, naming it and "
              "the estimate.",
         why="The reference grounds silently until it runs out of memory (its issue #253).",
         example="1: P(A) & Q(B) & R(C) >> T(A, B)   (a cross product of three predicates)",
         instead="1: P(A) & Q(B) & Link(A, B) >> T(A, B)"),
    Code("PSL455", "too-much-memory", E, "a rule would need more memory to ground than is available",
         what="Each rule's estimated groundings are priced at 1,200 bytes (the measured worst case "
              "of grounding and solving), and every join's exact size at its index arrays, before anything is "
              "allocated; above the budget the rule is refused, naming it and the bytes. The budget "
              "is `--max-memory` (`GroundConfig.max_memory`), else the memory available when "
              "grounding starts (MemAvailable, the cgroup limit, the address-space limit).",
         why="A ground-count limit alone does not protect memory: 25 M groundings (under the 50 M "
             "default) need 4 GB to ground alone, and the process would die out of memory.",
         example="1: L(X, K) & L(Y, K) >> T(K)   (5,000 rows of L sharing one K: 25 M groundings)",
         instead="1: L(X, K) & L(Y, K) & Near(X, Y) >> T(K)"),
    Code("PSL460", "unwritable-output", E, "an output path that cannot be written safely",
         what="Before any work, and again when writing, each output path is checked: its folder "
              "must exist (or be creatable: missing folders are created and named in a note) and "
              "be writable, and the path must be a regular file or absent. A symlink is written "
              "through to its target; a folder, FIFO, device or socket at the path, a symlink "
              "loop, a read-only folder or a parent that is a file is refused.",
         why="Outputs are replaced in one step (a temporary file, then a rename); doing that to a "
             "device or FIFO would replace the node itself, and writing into a path under a "
             "file or a read-only folder fails halfway.",
         example="pslc learn model.psl --data d -o /dev/null",
         instead="pslc learn model.psl --data d -o learned.psl"),
    Code("PSL463", "file-system-error", E, "the operating system refused a path the command was given",
         what="A path on the command line (or in a config) that the operating system will not use: "
              "a name too long, a symlink loop, a read-only or virtual file system (`/sys`, `/proc`), "
              "a full disk, a folder where a file is needed. The message names the path and the "
              "system's reason; the checks before any work catch the common cases with their own "
              "codes (PSL403/PSL404 for inputs, PSL460 for outputs), this one catches the rest.",
         why="Such a failure says nothing about pslc or the rules: it is reported as the input "
             "problem it is (exit 1), not as an internal error.",
         example="pslc infer model.psl --data d -o /sys/out",
         instead="pslc infer model.psl --data d -o out"),
)
