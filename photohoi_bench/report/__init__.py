"""report stage: aggregate a run's results frame into tables (Markdown / HTML / LaTeX), plots
(matplotlib PNGs), ``results --json`` figures and a Parquet export.

Entry points: :func:`photohoi_bench.report.build.write_report`,
:func:`photohoi_bench.report.build.results_json`, and the CLI command functions in
:mod:`photohoi_bench.report.commands`. The aggregation policy is documented in
:mod:`photohoi_bench.report.aggregate`.
"""
