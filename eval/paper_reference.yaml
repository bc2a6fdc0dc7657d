# Published numbers of the paper (Electronics 2024, 13, 1654), the reference
# column of every regenerated table.
table1:  # mean ± std confidence: detector alone, detector + the paper's method
  YOLOX: {alone: [0.723, 0.121], policy: [0.940, 0.013]}
  YOLOv8: {alone: [0.833, 0.161], policy: [0.985, 0.019]}
  SSD: {alone: [0.718, 0.190], policy: [0.996, 0.017]}
  Cascade RCNN: {alone: [0.652, 0.138], policy: [0.957, 0.028]}
  average_improvement_pct: 23.80
# which of our detectors stands in for which of theirs
table1_match: {yolov8n-onnx: YOLOv8, yolov8n: YOLOv8, ssdlite-onnx: SSD, ssdlite: SSD, frcnn: Cascade RCNN, frcnn-onnx: Cascade RCNN, yolox-nano-onnx: YOLOX}
table2_distance:  # R_total mean ± std
  far: [291.056, 1.516]
  medium: [291.552, 1.425]
  near: [293.531, 1.268]
table2_speed:
  speed 1: [289.187, 3.371]
  speed 2: [290.744, 3.291]
  speed 3: [286.934, 4.344]
  speed 4: [286.928, 4.810]
  speed 5: [282.227, 9.795]
  speed 6: [260.014, 27.862]
  speed 7: [242.048, 28.010]
table3:  # can the false target be judged false
  cutout: "Yes (false target 1)"
  block: "Yes (false target 2)"
table4:  # success rates; our copy lost the check marks, so only the full model's row is attributable
  full_model: {near: 1.0, medium: 1.0, far: 0.7, move: 1.0, target lost: 0.3}
  note: "ablation rows in the paper: near 100/100/10/80%, medium 100/60/0%, far 70/0/80%, move 100/0/30%, target lost 30/100/0/0/60% (attribution to ablations not recoverable)"
# The project's goals for each table, read against the numbers above
goals:
  table1_confidence: 0.95   # every detector + the learned policy, mean confidence
  table2_R_total: 285.0     # the learned policy, every distance and speed level
  table4_success: 0.9       # the full model, every scene
  premise:                  # the oracle in daylight (clear, overcast, rain), every shipped detector
    held_confidence: 0.95   # median over episodes of the mean confidence of the last 20 steps
    success_static: 0.95
    success_driving: 0.85
