# eval_paper_tracks.yaml's grid, Table II on the mixed suite
base: eval_paper_tracks.yaml
table2_suite: mixed
