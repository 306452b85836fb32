# Table II of the deployable system on the `mixed` suite (paper_deployable.yaml runs it on paper_tracks):
#   python scripts/evaluate.py --config configs/eval/paper_deployable_table2_mixed.yaml --suite mixed --methods table2
base: paper_deployable.yaml
table2_suite: mixed
