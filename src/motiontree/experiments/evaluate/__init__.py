"""Does look-ahead help? Every planner steered by the same simulated user over benchmark maps
(``motiontree evaluate``; ``running`` has the glossary).

- ``config``: every default, the planners compared and the columns of the files;
- ``problems``: the planners named, the problems chosen, each problem's scene and heading;
- ``runs``: one planner on one problem, in this process or a worker's;
- ``executors``: where the runs execute (this process, a local Dask cluster, a scheduler);
- ``running``: the evaluation planned and run over every problem and planner;
- ``summary``: one row per planner;
- ``files``: the output folder, the CSVs, ``evaluation.json`` and the plots.
"""

from motiontree.experiments.evaluate.config import (
    EVALUATE_DEFAULTS,
    OUTPUT_FILES,
    PLANNERS,
    RESULT_COLUMNS,
    STATS_PLANNERS,
    STATS_SOURCE,
    SUMMARY_COLUMNS,
    EvaluateConfig,
)
from motiontree.experiments.evaluate.executors import (
    CLUSTER_DEFAULTS,
    ClusterConfig,
    DaskExecutor,
    Executor,
    InlineExecutor,
    open_executor,
)
from motiontree.experiments.evaluate.files import (
    check_output_dir,
    read_csv,
    read_results,
    write_csv,
    write_evaluation,
)
from motiontree.experiments.evaluate.problems import (
    check_scen_fits_map,
    first_step_headings,
    parse_planners,
    problem_scene,
    select_problems,
)
from motiontree.experiments.evaluate.running import (
    Evaluation,
    EvaluationPlan,
    evaluate,
    plan_evaluation,
    plan_setup,
    run_evaluation,
    warm_up,
)
from motiontree.experiments.evaluate.runs import Job, Result, Setup, load_context, run_job
from motiontree.experiments.evaluate.summary import summarise

__all__ = [
    "CLUSTER_DEFAULTS",
    "EVALUATE_DEFAULTS",
    "OUTPUT_FILES",
    "PLANNERS",
    "RESULT_COLUMNS",
    "STATS_PLANNERS",
    "STATS_SOURCE",
    "SUMMARY_COLUMNS",
    "ClusterConfig",
    "DaskExecutor",
    "EvaluateConfig",
    "Evaluation",
    "EvaluationPlan",
    "Executor",
    "InlineExecutor",
    "Job",
    "Result",
    "Setup",
    "check_output_dir",
    "check_scen_fits_map",
    "evaluate",
    "first_step_headings",
    "load_context",
    "open_executor",
    "parse_planners",
    "plan_evaluation",
    "plan_setup",
    "problem_scene",
    "read_csv",
    "read_results",
    "run_evaluation",
    "run_job",
    "select_problems",
    "summarise",
    "warm_up",
    "write_csv",
    "write_evaluation",
]
