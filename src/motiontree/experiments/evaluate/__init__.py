"""Does look-ahead help? Every planner steered by the same simulated user over benchmark maps
(``motiontree evaluate``; ``running`` has the glossary).

- ``config``: every default, the planners compared and the columns of the files;
- ``problems``: the planners named, the problems chosen, each problem's scene and heading;
- ``runs``: one planner on one problem, in this process or a worker's;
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
    run_evaluation,
)
from motiontree.experiments.evaluate.runs import Job, Setup, init_worker, run_job
from motiontree.experiments.evaluate.summary import summarise

__all__ = [
    "EVALUATE_DEFAULTS",
    "OUTPUT_FILES",
    "PLANNERS",
    "RESULT_COLUMNS",
    "STATS_PLANNERS",
    "STATS_SOURCE",
    "SUMMARY_COLUMNS",
    "EvaluateConfig",
    "Evaluation",
    "EvaluationPlan",
    "Job",
    "Setup",
    "check_output_dir",
    "check_scen_fits_map",
    "evaluate",
    "first_step_headings",
    "init_worker",
    "parse_planners",
    "plan_evaluation",
    "problem_scene",
    "read_csv",
    "read_results",
    "run_evaluation",
    "run_job",
    "select_problems",
    "summarise",
    "write_csv",
    "write_evaluation",
]
