problem: chamber-sine
---
,A