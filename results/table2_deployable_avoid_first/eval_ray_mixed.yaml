# eval_ray_paper_tracks.yaml's grid, Table II's ray column on the mixed suite
base: eval_ray_paper_tracks.yaml
table2_suite: mixed
