# The headline figures, one row per benchmark: the one place they are written. The README's
# results table and the summary at the top of docs/results.md are generated from this file
# (`python scripts/results_table.py --write`; tests/test_results_table.py fails when they
# differ). Each figure's command and its run are in docs/results.md.
columns: [dataset, command, held-out score, paper, comparison]
rows:
  - dataset: block push (state)
    command: "`make demo` (18.7 min from a fresh clone)"
    held-out score: "0.930 of 1 (goal removed 0.000); goals by block positions alone 0.980"
    paper: "0.90"
    comparison: "C-BeT 0.907 [0.855, 0.958] above unimodal C-BeT, BeT, GCBC, WGCSL, GoFAR, C-IBC, GTI, RIL (the highest, 0.663 [0.575, 0.751]) and Play-LMP, 3 seeds each (`dvc repro compare_method@blockpush-<method>`)"
  - dataset: kitchen (state)
    command: "`make demo DATASET=kitchen` (49.8 min from a fresh clone)"
    held-out score: "3.00 of 4 tasks (goal removed 0.07); asked by outcome, 2.94 over the 35 four-task combinations (goal removed 0.24)"
    paper: "2.80"
    comparison: "C-BeT 2.42 above BeT 1.60, GCBC 0.95, WGCSL 0.65, GoFAR 0.50, RIL 0.51, Play-LMP 0.36 and GTI 0.02, 3 seeds each (`dvc repro compare_method@kitchen-<method>`; C-IBC not run yet)"
  - dataset: fork road (camera)
    command: "`make demo DATASET=fork` (32.0 min from a fresh clone, the chain 29.5)"
    held-out score: "0.967 of 1 (route goals 0.963, goal removed 0.567 with route goals 0.400); training seed 1 0.975; a second goal set 0.942 and 0.967"
    paper: "0.98"
    comparison: "5 seeds: C-BeT 0.962 [0.906, 1.018] above unimodal C-BeT 0.660 [0.534, 0.786], BeT 0.638 [0.592, 0.685] and GCBC 0.513 [0.371, 0.656]; route labels 0.978 at 3 seeds of a first run"
  - dataset: block push (camera)
    command: "`dvc repro evaluate_visual@blockpush`"
    held-out score: 0.225 of 1
    paper: ""
    comparison: "[docs/visual-ablation.md](docs/visual-ablation.md)"
  - dataset: kitchen from two cameras (the paper's real robot)
    command: "`make demo DATASET=kitchen_visual` (the chain about 31 min)"
    held-out score: "unseen conditionings: single task 26/50, 1.43 tasks per run on pairs; the play's own: 32/50, 1.10"
    paper: "24/50; 1.1"
    comparison: "`dvc repro compare_visual_summary@kitchen_visual`, unseen, 2 seeds: C-BeT 33.0/50 and 1.12, unimodal C-BeT 32.5/50 and 1.00, BeT 27.0/50 and 0.87 (paper 24, 13, 12 of 50; 1.1, 0.37, 0.47)"
