# The paper's episodes (Table I) on real S3DIS, for `panav evaluate --episodes docs/s3dis_episodes.yaml`.
# The paper does not name its rooms: these pairs are far apart on the published room graphs
# (panav's src/panav/data/s3dis_topology) and have several candidate routes. `area` is a map folder, relative to
# this file: build them first (see the docs, "How to: reproduce Table II on S3DIS").
episodes:
  - {area: ../maps/Area_3, start: office_1, goal: office_9, instruction: "send a classified file from the office to the HR office"}
  - {area: ../maps/Area_3, start: office_1, goal: conferenceRoom_1, instruction: "send fragile equipment from the office to the meeting room"}
  - {area: ../maps/Area_3, start: office_1, goal: WC_1, instruction: "send medicine from the office to the bathroom"}
  - {area: ../maps/Area_4, start: office_17, goal: office_13, instruction: "send a classified file from the office to the HR office"}
  - {area: ../maps/Area_4, start: office_17, goal: conferenceRoom_1, instruction: "send fragile equipment from the office to the meeting room"}
  - {area: ../maps/Area_4, start: office_17, goal: WC_4, instruction: "send medicine from the office to the bathroom"}
  - {area: ../maps/Area_5a, start: office_31, goal: office_5, instruction: "send a classified file from the office to the HR office"}
  - {area: ../maps/Area_5a, start: office_31, goal: conferenceRoom_2, instruction: "send fragile equipment from the office to the meeting room"}
  - {area: ../maps/Area_5a, start: office_31, goal: WC_1, instruction: "send medicine from the office to the bathroom"}
