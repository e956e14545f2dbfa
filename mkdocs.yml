# The documentation site: `.venv/bin/mkdocs serve` (locally), `.venv/bin/mkdocs build --strict` (CI, .ci/run).
# Pages live under docs/; every page is in `nav` (a page left out is a warning, so --strict fails).
site_name: afa
site_description: Robust visuomotor policies from frozen vision models (Attentive Feature Aggregation), as a Snakemake study
docs_dir: docs
site_dir: site
strict: true

# Lists and code fences right after a paragraph line render as on GitHub (tools/mkdocs_hooks.py).
# The snapshots' PDF figures are rendered to PNG at build time and shown where a page has a figures marker
# (tools/mkdocs_figures.py; pdftoppm from poppler-utils).
hooks:
  - tools/mkdocs_hooks.py
  - tools/mkdocs_figures.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# The results snapshots' tables are pages their READMEs name, not pages of the navigation.
not_in_nav: |
  table_*.md
  fingerprint.md
  twin_diagnostics.md

nav:
  - Home: index.md
  - Installation: installation.md
  - Getting started: quickstart.md
  - Troubleshooting: troubleshooting.md
  - The study:
      - The study and its DAG: study.md
      - The paper's protocol: paper-protocol.md
      - Configuration: configuration.md
  - Parts:
      - Environment and demonstrations: parts/demonstrations.md
      - The PVR zoo: parts/pvrs.md
      - Poolings, policy and training: parts/policy.md
      - Evaluation and domains: parts/evaluation.md
      - Statistics: statistics.md
      - LeRobot baselines: parts/baselines.md
      - Attention analysis: parts/analysis.md
  - Results:
      - The default run: results/default-run.md
      - The CPU study: results/cpu-study.md
      - The SO-101 twin (Table II): results/twin.md
      - Figures of every snapshot: gallery.md
      - How the default run was made: default-run/README.md
      - How the CPU study was made: cpu-study/README.md
      - How the SO-101 twin run was made: twin-run/README.md
      - "The twin's diagnostic ladder, first rungs": twin-run/ladder/README.md
      - "The twin on the new grasp and camera (PVR at 3 seeds)": twin-run/grasp-camera/README.md
      - The KUKA pushing twin's run: kuka-run/README.md
  - Robots:
      - Real robots (your LeRobot dataset): robots.md
      - The SO-101 twin: twin.md
      - The KUKA pushing twin: kuka.md
  - Running on a cluster: cluster.md
  - Reproducibility and faults:
      - "Reproducibility: the same bits": reproducibility.md
      - Reruns and faults: faults.md
  - Development:
      - Tests, layout and this site: development.md
      - Benchmarks: benchmarks.md
      - Design notes: design.md
  - API reference:
      - The packages: api/index.md
      - Python quick start: python.md
      - afa.core: api/core.md
      - afa.io: api/io.md
      - afa.sim: api/sim.md
      - afa.pvr: api/pvr.md
      - afa.policy: api/policy.md
      - afa.baselines: api/baselines.md
      - afa.evaluation: api/evaluation.md
      - afa.analysis: api/analysis.md
      - afa.report: api/report.md
      - afa.robots: api/robots.md
      - afa.doctor: api/doctor.md
  - Changelog: changelog.md
  - Licences: licences.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      # One template overridden: a package's re-exports are documented once, where they are defined.
      custom_templates: tools/mkdocs_templates
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            # Several docstrings document two parameters in one line ("x, y: ..."), which Google style does
            # not split; they render as written, so griffe's remarks on them are not build warnings.
            docstring_options:
              warnings: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            show_submodules: true
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: false
            show_if_no_docstring: false
