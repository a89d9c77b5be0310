# The docs site: `make docs` (or `mkdocs build --strict`) writes it into site/, which is not committed.
# Strict: a broken link, a page missing from the nav's targets or an API name that does not
# resolve fails the build (`make test` builds it).
site_name: olistvrp
site_description: An open benchmark and dataset toolkit for repeated vehicle routing on real delivery data
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false

validation:
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
  - admonition
  - attr_list

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            filters: ["!^_"]

nav:
  - Home: index.md
  - Command reference: cli.md
  - Pipeline:
      - ETL: etl.md
      - Road costs: roads.md
      - Instances: instances.md
      - Solvers: solvers.md
      - Initializers: initializers.md
      - EARLI: earli.md
      - DeepACO: deepaco.md
      - Evaluation: evaluation.md
  - Benchmark:
      - Suites: suites.md
      - Studies: studies.md
      - Submissions: submissions.md
      - Results: results.md
  - Plugins: plugins.md
  - Shipped models: models.md
  - Guarantees:
      - Reliability: reliability.md
      - Contracts: contracts.md
  - API reference:
      - api/index.md
      - olistvrp.build: api/build.md
      - olistvrp.train: api/train.md
      - olistvrp.evaluate: api/evaluate.md
      - olistvrp.report: api/report.md
      - olistvrp.solve: api/solve.md
      - olistvrp.load: api/load.md
      - olistvrp.synth: api/synth.md
      - olistvrp.info: api/info.md
      - olistvrp.bks: api/bks.md
      - olistvrp.export: api/export.md
      - olistvrp.PoolOptions: api/PoolOptions.md
      - olistvrp.MatrixOptions: api/MatrixOptions.md
      - olistvrp.InstanceOptions: api/InstanceOptions.md
      - olistvrp.BuildResult: api/BuildResult.md
      - olistvrp.EarliOptions: api/EarliOptions.md
      - olistvrp.DeepACOConfig: api/DeepACOConfig.md
      - olistvrp.HeatmapConfig: api/HeatmapConfig.md
      - olistvrp.TrainResult: api/TrainResult.md
      - olistvrp.SynthSet: api/SynthSet.md
      - olistvrp.DatasetInfo: api/DatasetInfo.md
      - olistvrp.BksResult: api/BksResult.md
      - olistvrp.ExportedFile: api/ExportedFile.md
      - olistvrp.ReportResult: api/ReportResult.md
      - olistvrp.SolveResult: api/SolveResult.md
      - olistvrp.Instance: api/Instance.md
      - olistvrp.Solution: api/Solution.md
      - olistvrp.check_solution: api/check_solution.md
      - olistvrp.solution_cost: api/solution_cost.md
      - olistvrp.register_initializer: api/register_initializer.md
      - olistvrp.make_result: api/make_result.md
      - olistvrp.InitResult: api/InitResult.md
      - olistvrp.register_solver: api/register_solver.md
      - olistvrp.SolverRun: api/SolverRun.md
      - olistvrp.SolverFacts: api/SolverFacts.md
      - olistvrp.RegistryError: api/RegistryError.md
      - olistvrp.UnknownName: api/UnknownName.md
      - olistvrp.Unavailable: api/Unavailable.md
      - olistvrp.__version__: api/version.md
  - Notes:
      - notes/index.md
      - EARLI training runs: notes/earli-training.md
      - EARLI inference: notes/earli-inference.md
      - EARLI starts per solver: notes/earli-starts.md
      - EARLI sensitivity runs: notes/earli-sensitivity.md
      - DeepACO runs: notes/deepaco-runs.md
      - ETL benchmark: notes/etl-benchmark.md
      - HGS settings: notes/solvers-hgs.md
