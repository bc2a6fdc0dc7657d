# Every table of the paper: Tables 1-4 (and the Figure 5 and 8 plots).
name: paper
description: The paper's Tables 1-4
table: group
includes: [confidence, distance, speed, false-target, ablation]
