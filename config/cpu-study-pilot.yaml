# The CPU study's task-selection pilot (issue 42), fixed before the study runs. Which of the paper's tasks
# the study uses is decided by this pilot and the rule in config/cpu-study.yaml's header, not by the study's
# own results. The cheapest cells of the claim (EfficientNet-Lite0, PVR and PVR+AFA, one seed), at the study's
# demonstrations, training and evaluation sizes, on the seven of the paper's ten tasks whose scripted expert
# succeeds in >= 9 of 10 episodes (../shared FACTS: box-close 1.0, bin-picking 0.9, coffee-pull 1.0,
# assembly 1.0, drawer-open 1.0, pick-place-wall 1.0, button-press-wall 1.0; disassemble 0.7, shelf-place 0.8
# and peg-insert-side 0.8 are left out). Run its rollouts with
#   snakemake --cores 2 $(for t in box-close bin-picking coffee-pull assembly pick-place-wall drawer-open \
#     button-press-wall; do for p in global afa; do
#     echo results/eval/efficientnet_lite0/$p/$t-v3/seed0/rollouts.csv; done; done) \
#     --configfile config/cpu-study-pilot.yaml
tasks: [box-close-v3, bin-picking-v3, coffee-pull-v3, assembly-v3, pick-place-wall-v3, drawer-open-v3,
        button-press-wall-v3]
pvrs: [efficientnet_lite0]
poolings: [global, afa]
seeds: [0]
demos: {n_episodes: 10, max_steps: 175, max_tries_factor: 3}
train: {steps: 400, warmup_steps: 20}
evaluate: {domains: [id, lighting, texture], n_rollouts: 4, max_steps: 100}
