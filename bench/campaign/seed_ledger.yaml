# Held-out seeds consumed by evaluations (cdsm_core/study/seed_ledger.py): appended by
# `cdsm campaign --stage evaluate`; an evaluation on seeds listed here is refused
# unless --reuse-held-out.
consumed:
- first: 100000
  last: 100199
  protocol: none written (before protocol.md)
  date: '2026-12-16'
  laws: [theorem1, theorem2, pid, pd_gravity, theorem1_fixed, theorem1_no_robust]
  reused: false
  note: commit 5bfbc99, tuned gains of the first tuning
- first: 100000
  last: 100199
  protocol: none written (before protocol.md)
  date: '2026-12-17'
  laws: [theorem1, theorem2, pid, pd_gravity, theorem1_fixed, theorem1_no_robust]
  reused: true
  note: commit 12f1880, after the tuning budget and loop changed
- first: 100000
  last: 100199
  protocol: none written (before protocol.md)
  date: '2026-12-17'
  laws: [theorem1, theorem2, pid, pd_gravity, theorem1_fixed, theorem1_no_robust]
  reused: true
  note: commit 975d28b, after a plant change; results.csv and report.md are this one
