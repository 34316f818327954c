"""pipelines/row_aliases.py: rows whose runs are another row's flags under a grid name
(pipelines/runs.mk: best is nexusgs-d995-p20). tables.py counts such a run as a seed of the
named row where that row's own runs have the same train flags; paper_status.py counts it
the same way."""
SAME = {"nexusgs-d995-p20": "best"}
