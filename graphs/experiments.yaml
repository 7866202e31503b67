# The paper's experiment set in the simulated cell (section "Experiments"): each experiment
# is a graph plus --set overrides, run for seeds 1..N through `seed_param`.
#   flowgrasp experiments graphs/experiments.yaml --seeds 5 --out out/experiments [-j 2]
# writes out/experiments/summary.md, summary.csv, runs.csv and runs/ (reports and logs).
# Graph paths are relative to this file.
version: 1
seed_param: cell.seed
experiments:
  # Model-free (EVS): sizes (small, medium, large hexahedra), shapes (heptahedron,
  # octahedron-6, octahedron-8; model-free only, as in the paper), and sizes in low light.
  - name: model_free_sizes
    graph: model_free.yaml
    set: [cell.scene=sizes]
  - name: model_free_shapes
    graph: model_free.yaml
    set: [cell.scene=shapes]
  - name: model_free_sizes_low_light
    graph: model_free.yaml
    set: [cell.scene=sizes, cell.lighting=low]
  # Model-based (PBVS): sizes in normal and low light.
  - name: model_based_sizes
    graph: model_based.yaml
    set: [cell.scene=sizes]
  - name: model_based_sizes_low_light
    graph: model_based.yaml
    set: [cell.scene=sizes, cell.lighting=low]
