name: borealtc
title: BorealTC — Husky A200 on five outdoor surfaces (LaRocque et al., IROS 2024)
folder: borealtc
loader: borealtc
licence: CC0 1.0
home: https://github.com/norlab-ulaval/BorealTC (folder data/borealtc)
classes: [asphalt, flooring, ice, sandy_loam, snow]
excluded_classes: [mixed]
views:
  pro:
    rate: 6.5
    description: motor currents and wheel speeds at their own 6.5 Hz grid, with derived energy features
  imu:
    rate: 100.0
    description: IMU at 100 Hz with the pro channels attached causally (zero-order hold by default)
feature_sets:
  set_1: {view: pro, columns: [curL, curR, velL, velR]}
  set_2: {view: pro, columns: [curL, curR, velL, velR, Ke1]}
  set_3: {view: pro, columns: [movedir, Ke1]}
  set_7_extra: {view: pro, columns: [movedir, powerL, powerR]}
  set_4: {view: imu, columns: [velL, velR, wx, wy, wz, ax, ay, az]}
  set_5: {view: imu, columns: [curL, curR, velL, velR, wx, wy, wz, ax, ay, az]}
  set_6: {view: imu, columns: [curL, curR, velL, velR, Ke1, wx, wy, wz, ax, ay, az]}
seq_len:
  # window length in rows per view and model: the paper's tuned values (its experiment configs, common.seq_len)
  pro: {cnn: 8, rnn: 7, transformer: 7, mamba: 7}
  imu: {cnn: 80, rnn: 80, transformer: 40, mamba: 70}
constants:
  wheel_radius:
    value: 0.13
    unit: m
    source: "BorealTC code, utils/constants.py (HuskyConstants.ugv_wr); the ROS value 0.1651 m is not used"
  gear_ratio:
    value: 78.71
    unit: "1"
    source: "BorealTC code, utils/constants.py (HuskyConstants)"
  armature_resistance:
    value: 0.46
    unit: ohm
    source: "BorealTC code, utils/constants.py (HuskyConstants, Reina 2016 + manufacturer specs)"
  back_emf_constant:
    value: 0.04488
    unit: V·s/rad
    source: "BorealTC code, utils/constants.py: Ke = 0.141/π"
  no_load_current:
    value: 1.35
    unit: A
    source: "BorealTC code, utils/constants.py (HuskyConstants)"
  effective_track:
    value: 1.1
    unit: m
    source: "BorealTC code, utils/constants.py: effective (slip) track Bs"
fetch:
  # `surfclass fetch borealtc`: every file of data/borealtc, one request each, from the commit pinned in `ref`
  # (sizes and sha256 of the project's reference copy, checked against that commit). Four IMU files of at least 4 MiB (FLOORING/imu_04,
  # FLOORING/imu_06, ICE/imu_01, MIXED/imu_00) were absent from every copy checked here and may be Git LFS
  # objects: they are optional, fetched through lfs_url when raw.githubusercontent.com serves an LFS pointer,
  # verified against the pointer's sha256, and reported as missing when the server has none. prepare leaves
  # their runs out of the imu view only (their pro files are present).
  method: files
  home: https://github.com/norlab-ulaval/BorealTC/tree/2e64df4074f28f7e037b22eb4dc0f26843e24e69/data/borealtc
  layout: <CLASS>/pro_XX.csv and imu_XX.csv
  ref: 2e64df4074f28f7e037b22eb4dc0f26843e24e69
  url: https://raw.githubusercontent.com/norlab-ulaval/BorealTC/{ref}/data/borealtc/{name}
  lfs_url: https://media.githubusercontent.com/media/norlab-ulaval/BorealTC/{ref}/data/borealtc/{name}
  files:
    - {name: ASPHALT/imu_00.csv, size: 633777, sha256: d03235a59a2fe86b8a3a31f1080834b818fd4920bde6b177f2042486bad38c27}
    - {name: ASPHALT/imu_01.csv, size: 3147416, sha256: 6383b4538c034bf7b25e8a8e7da95de0f008c800180dc31863e3a81f4c6480ba}
    - {name: ASPHALT/imu_02.csv, size: 115169, sha256: 3ff77d43f438144cfa0ae26a66d7830e45efc6bdac575a25a5f802b078f218f7}
    - {name: ASPHALT/imu_03.csv, size: 1072337, sha256: e1a18e7a55f4728d4fdcafcc13fa637823cf34c5e0a18c0b14b9454542599063}
    - {name: ASPHALT/imu_04.csv, size: 618005, sha256: f86533cee45c4065e82895abee4c30e8c50c918507c5668304abc87ff49a5b29}
    - {name: ASPHALT/imu_05.csv, size: 890840, sha256: ed8142bed6248797eefb9453042b6879a8a82cd39ee51e16e9b60db77cc758c8}
    - {name: ASPHALT/imu_06.csv, size: 498303, sha256: 2e2ce4f730c6d3b853f5f6dba3592afc675835cd299ae8f67df73e65f5061489}
    - {name: ASPHALT/pro_00.csv, size: 22116, sha256: 8eb7e72399bad281a7e3cefc03b512e3162ec672c7e769e1b1edc9b4473f634b}
    - {name: ASPHALT/pro_01.csv, size: 107479, sha256: 87b4b9c65830d5b49b214089ee48c1bcff98a3d85a1ec6652640d9c4fe9df8db}
    - {name: ASPHALT/pro_02.csv, size: 4247, sha256: 39de0fb71629598ef89b0876b781067036f63f72adf0a80ddc36e94034cdbe3e}
    - {name: ASPHALT/pro_03.csv, size: 36937, sha256: c077cd8c858e2a98b3362dce941f6bf670f7f2c885a56fe96fc0ba8bb97d7b4f}
    - {name: ASPHALT/pro_04.csv, size: 21132, sha256: d9de5af823e2d7930e2d1565a3cb0fa437613145a5a8e89d2bbb42f9ae7b2c50}
    - {name: ASPHALT/pro_05.csv, size: 31024, sha256: bf54c625daed2f8b6f4088fdb033e07a39ab06acc00423ad7ee700198f3b4662}
    - {name: ASPHALT/pro_06.csv, size: 17684, sha256: 5aa3662f68b6e9dca4befa70fb0f761eb3cc38fc776ed0cff60bff3a1a6ad97c}
    - {name: FLOORING/imu_00.csv, size: 3188350, sha256: 00ffcd3cf3a4ea86c05d33fcf473665f18cce0799720b9cecf99107fc274d511}
    - {name: FLOORING/imu_01.csv, size: 241559, sha256: d964308b80eceae3b795318dd7dcd0e67d38319ec64586e5c5f2994da90527c8}
    - {name: FLOORING/imu_02.csv, size: 306471, sha256: 49ec408f0648ec1efcb9ad337731dde3158c19c377a4745d96aa890dc668cfd2}
    - {name: FLOORING/imu_03.csv, size: 2671165, sha256: 3581bef4d3231e96915f869440bb8fdd9f3b14f74f2cefedc7fb2d8789bc1564}
    - {name: FLOORING/imu_04.csv, optional: true}
    - {name: FLOORING/imu_05.csv, size: 3415919, sha256: 10b1aa9b718d142771d05017e5231fedc2ca1c02e401bcfe3e5c95bb8b17ee59}
    - {name: FLOORING/imu_06.csv, optional: true}
    - {name: FLOORING/imu_07.csv, size: 1877365, sha256: effb6dc3e9d08a926e28a11b071bc7a248b13fab18b6d1df1ea54acc49b1f445}
    - {name: FLOORING/imu_08.csv, size: 274586, sha256: 089514f8f95ce35962b7992b7cf683f7e990530bb12c1ba522f5797144395795}
    - {name: FLOORING/imu_09.csv, size: 1578497, sha256: 6224e68b77bc7f646f8215228a05660f7146d6814552466215bb3a9144d5310f}
    - {name: FLOORING/pro_00.csv, size: 109955, sha256: 48a0ddb98a4f20b473c0d7ad924ed4ad7d2b91607d4c4c1a3a015e227edd0fd8}
    - {name: FLOORING/pro_01.csv, size: 8530, sha256: 2c487ed552ce02ed0cf32f069b6dfe362fe082ef68338ec9369e0d8b4bd44228}
    - {name: FLOORING/pro_02.csv, size: 11101, sha256: 7bc7de708b798c301d4eef438bbda9b4e332cc7e298a23bb6bb07dc33d442917}
    - {name: FLOORING/pro_03.csv, size: 90344, sha256: 42664751dfce5c0ad5d2fbc0de9068d897cddb61978d99568aad7043929075f6}
    - {name: FLOORING/pro_04.csv, size: 179766, sha256: 66c5f1d0b57ddbdb74cc30c8a41ab1741a942f443671853c984202a22a083091}
    - {name: FLOORING/pro_05.csv, size: 117573, sha256: 92c690e76e793a3e32337965a4b3315c119ad6989834eb26cdcedc5456f55ab2}
    - {name: FLOORING/pro_06.csv, size: 262959, sha256: d3a09f0f35b9c7a79269634989c300264886952b3497c2cd40534f0df5662308}
    - {name: FLOORING/pro_07.csv, size: 64549, sha256: a7f7987fd61125c4879436a6bb643f634bac41442f61c256172568eb35243ee5}
    - {name: FLOORING/pro_08.csv, size: 9717, sha256: 19a5513399458b6c623b6ac37dba21c7ab36eb1c88bd242998486142e4a29e2a}
    - {name: FLOORING/pro_09.csv, size: 53862, sha256: ad86d68214c2e0c37870efc5ef623454b0482065f965abdbd45b12b7ed81f3e0}
    - {name: ICE/imu_00.csv, size: 3005832, sha256: fecf99a7df190c9101338f2478919ee8effae96d91c0d674b0900a1a94e60142}
    - {name: ICE/imu_01.csv, optional: true}
    - {name: ICE/imu_02.csv, size: 681614, sha256: 4f13c50fee50b47bf1500fbe9d900f420ce5813ca2176abb60b75e8b34e4625e}
    - {name: ICE/imu_03.csv, size: 535497, sha256: 751e54a72236675c11ffc6655abd549c41e2ba2476af4d4546c369561e482f2f}
    - {name: ICE/imu_04.csv, size: 220725, sha256: 1f89d8c72f205d30ac09c2d50aac819da27640d1650c99ff0ef56242a3457c69}
    - {name: ICE/imu_05.csv, size: 727996, sha256: 0c3e9cc2fa4363da81122ab3a522f217bfd6d9737a24165fa88bb94945134e05}
    - {name: ICE/imu_06.csv, size: 1112528, sha256: 5905992eca2a9a691731b00658b8bed7d6db3a929aa19e5494baca9c1e4e50f1}
    - {name: ICE/imu_07.csv, size: 227291, sha256: 8e440935da6e6920b5666430d68d82d385593504c4de0cdd76cd98c4761aaaf5}
    - {name: ICE/imu_08.csv, size: 1416245, sha256: 22fdf62dbe07d932a958bf47eccce4bd8c07d4793e0fee1fbec89c6781d32787}
    - {name: ICE/imu_09.csv, size: 293308, sha256: 3df6e67e38dfc58d1fb1a01b21187a994c12dc86b3074991d893d8642a287aa1}
    - {name: ICE/imu_10.csv, size: 1652695, sha256: 797e54829e53155c0a3719e602b92463913d23a84a4aab5ded78e930c78922b2}
    - {name: ICE/imu_11.csv, size: 200497, sha256: 96e78f17d4a57112dc1b61ee3356e4e4d0c8f8591995d5ce47de6ff4f0bbcaf4}
    - {name: ICE/imu_12.csv, size: 427337, sha256: 1ddec0d1e8a2979310b3cea1d01de8d2095ea8a77df1f36872e9f6299c9a6c63}
    - {name: ICE/pro_00.csv, size: 104003, sha256: 9c1d56591bf830a4edc57fa7676a41abb8baabf1319e6da19f4f966dee89b335}
    - {name: ICE/pro_01.csv, size: 612174, sha256: f7f5d426d67e1101f5db881cc1fbf7f88611bc752c2d0ac8f273edf129dd5c98}
    - {name: ICE/pro_02.csv, size: 23721, sha256: 51735ef066abb621c4269be1bb5353a99ddd9478f108c2aecda5bd206b6ed7da}
    - {name: ICE/pro_03.csv, size: 18321, sha256: 6cbd4d8efb4412a1b754f44987b5e508ba590ba1bcb2989a48141de2ceb579e8}
    - {name: ICE/pro_04.csv, size: 7601, sha256: 59db309ce526d5e0855a5ecd81aea919e7dc7735e2c42890f1364f4bbbcf70c1}
    - {name: ICE/pro_05.csv, size: 25785, sha256: e3157855de8b4735f2d7fe5e771bff850da97bdddcf797c5111c4f3b8e75a531}
    - {name: ICE/pro_06.csv, size: 39247, sha256: 036bec9694e91173abd685a5dc84196300a3a10273dcb0e95a03aba63269a410}
    - {name: ICE/pro_07.csv, size: 8154, sha256: 63e82a4194c2084481272d36ed413d71ab9502567c47944217b7db86b8e54c3c}
    - {name: ICE/pro_08.csv, size: 50384, sha256: dc2b43c68279a6aad608f6629239b5bac1fb1f4807dfebc6f06a95d5e65b3ce9}
    - {name: ICE/pro_09.csv, size: 10230, sha256: 709196b068aa3377c1318b426409a6c2998d807f8a28ba825abc43be4ff66ab1}
    - {name: ICE/pro_10.csv, size: 58115, sha256: c239288dee514469221b8722a0b4fc98b33e34899078bafa2441baac15ffa185}
    - {name: ICE/pro_11.csv, size: 6700, sha256: 355bed15c9231051215744d2f989e3f0b1b2175ac056805c55bbbf7395305cc2}
    - {name: ICE/pro_12.csv, size: 14782, sha256: d55c54ec04cf8026aa4f52aa9292b22c9ec8845b6aa834b8419a321e98788839}
    - {name: MIXED/imu_00.csv, optional: true}
    - {name: MIXED/pro_00.csv, size: 444504, sha256: 045cfc8e6409a6373a9b7fb682494bac9158b9d3f8c611b089fa79486e9cc9be}
    - {name: SANDY_LOAM/imu_00.csv, size: 114131, sha256: 79a13792408fe799133253203adc67a44cf5becc015f6fffb624dd5dc1143c29}
    - {name: SANDY_LOAM/imu_01.csv, size: 631227, sha256: 7953de9f69b81ef4e1addf3443dabc4ce113b29edd2caa48a1955452c344e72a}
    - {name: SANDY_LOAM/imu_02.csv, size: 496694, sha256: 4b826be39f89f1bc6a5ab5e01155f26db089be54e37db129e691ae73e6e62d21}
    - {name: SANDY_LOAM/imu_03.csv, size: 481720, sha256: b0f7a3d5baa31bc5a253536e58a0bdb97cbb9d27f24dbcae60d83b0ae63025da}
    - {name: SANDY_LOAM/imu_04.csv, size: 611985, sha256: 3c8ad16939cc09b2e6203b45dc596c5cc9d2ca7e083273052022d72cf1b04b1d}
    - {name: SANDY_LOAM/imu_05.csv, size: 513177, sha256: cb8ba8906171fe4d9b43ad6ac4176c979991a93d1053695650debc1cfa0678d7}
    - {name: SANDY_LOAM/imu_06.csv, size: 680585, sha256: 036299c366db19d73b299264836737b81da29c4de5830568488f96ef86f3125a}
    - {name: SANDY_LOAM/imu_07.csv, size: 600840, sha256: 7003d4f96065f6f142b11e863df05df1e36dde56ecba935df9321ffffd970a7d}
    - {name: SANDY_LOAM/imu_08.csv, size: 532461, sha256: 7217d0f930112cca5207dea9ae739c5fdb0618e4eed55c6af82024b04f85244a}
    - {name: SANDY_LOAM/imu_09.csv, size: 259119, sha256: 321b78faf845f4c1bff50c16fd8653c949d7c502244ad888de8e54eb74beeda3}
    - {name: SANDY_LOAM/imu_10.csv, size: 1077716, sha256: 0cd250871a6e5008b209d5ebc43715887176ea135bf0f269ef2716bc217673e5}
    - {name: SANDY_LOAM/imu_11.csv, size: 557566, sha256: f9bcdc99006644194a6bb4a28c9aa7ff2e4b133c09c96a2a4b2e9422c75d6307}
    - {name: SANDY_LOAM/imu_12.csv, size: 803738, sha256: 19673154d0b5b6d20a4c2d836aa53848293f9ada2c487bc4e31ea013abfbe22f}
    - {name: SANDY_LOAM/imu_13.csv, size: 708940, sha256: 25ab98ea63b80218a38e5e10f199b3cdd89477075e4e605f65919f5d5ac10f7b}
    - {name: SANDY_LOAM/pro_00.csv, size: 4250, sha256: 55612d0ebde13e7e731421bcca65b92bb350f3d983f3d7c148bd83382b73d6c9}
    - {name: SANDY_LOAM/pro_01.csv, size: 21453, sha256: 7e4d8e9a84de17eff9ca081ac0dd41e22cc1b33bc4c59b03a8542eb8e5e8db69}
    - {name: SANDY_LOAM/pro_02.csv, size: 18477, sha256: 610072ec4752fe1e547c5b28e6ca0f1a4abd7e5baab24990d00a32a891861eaa}
    - {name: SANDY_LOAM/pro_03.csv, size: 17736, sha256: 4d7d3709634ba8e305a59c47c3f1846aa745ed1d06a3846f553fb450bb8c756c}
    - {name: SANDY_LOAM/pro_04.csv, size: 22660, sha256: 64c5330dca26aaf4524c4af7c3a88ab02c693f4cf4dc81378be98cddd2527226}
    - {name: SANDY_LOAM/pro_05.csv, size: 18351, sha256: b3484de6549b3bbd0a95f98aa22fc5e5608525e64f743a4ebe957750474dcca3}
    - {name: SANDY_LOAM/pro_06.csv, size: 24050, sha256: bf050fdd1c784403fb3e461724932a43b85b0bd93550f4c69f5002147b89bada}
    - {name: SANDY_LOAM/pro_07.csv, size: 21755, sha256: 9cbb19631ca54b2b462e265efe47a0e10d5a0d1ffddf10fd4b69494b8cc834ac}
    - {name: SANDY_LOAM/pro_08.csv, size: 19053, sha256: dd02568f0d86ca331f1f1c0aa8d6c194878a4d8ca81c4dcb7caf285341aaf80e}
    - {name: SANDY_LOAM/pro_09.csv, size: 9312, sha256: 5974be1192f2474d58e08160dd0d53925f26f2fba3b52edd5300ae3536649288}
    - {name: SANDY_LOAM/pro_10.csv, size: 39437, sha256: 112fc8b93cd692102582e4ebf1bfa3b9cfbd49ba428d0c403fede83f93f0320a}
    - {name: SANDY_LOAM/pro_11.csv, size: 20990, sha256: b12f5725accf77ad6fc0238a14768ef606edc12e41f0de3d73eb7348a7113ab5}
    - {name: SANDY_LOAM/pro_12.csv, size: 27823, sha256: d1c1390d2968325671bb5461c9da45e58c3b3ffc0446b41f2c67d5078ae48b61}
    - {name: SANDY_LOAM/pro_13.csv, size: 25702, sha256: 35ef42a59009bf5cc55a0beca6bfe8d2201225725e6b213c43ecf80f36af825a}
    - {name: SNOW/imu_00.csv, size: 281973, sha256: b6599ed8da97a0e3212ae4569bc2331d949e5ab11272ab6435a1058875b22485}
    - {name: SNOW/imu_01.csv, size: 405782, sha256: a2f31c9dc0b0690973867dac6248622dc925dde741bae21dae0823603b7f3239}
    - {name: SNOW/imu_02.csv, size: 452434, sha256: db6d04db4692aed57b08c8a2212c26d1027cd28bca6b63117e70905aa8c88efc}
    - {name: SNOW/imu_03.csv, size: 423748, sha256: 1c32ee41f32e36c8e413fc0d39bea28ddd8771f61cd27cfcbf900330392c41dc}
    - {name: SNOW/imu_04.csv, size: 267500, sha256: 6725a8d90f22988ce81ef9f4c067a356a4633e9af9061026f5abb784c636d5e8}
    - {name: SNOW/imu_05.csv, size: 682243, sha256: 1d8890ca8f02768188d5f700fad88098e50c9dcff3b480b33deefbc9781e76db}
    - {name: SNOW/imu_06.csv, size: 1251967, sha256: 78c0b1c19745dca9c638dd8e1331d92e2f33cf5e7bd48a14c7eccbb0e662f2d6}
    - {name: SNOW/imu_07.csv, size: 664497, sha256: 63a2743989559fdae4218471b539f6227df4e0d95559aa786ec7d75ba096f8a5}
    - {name: SNOW/imu_08.csv, size: 271676, sha256: 625265ad60680e647572967ad4c2e38f1736989a588354fb888ca1b2e3b97dd4}
    - {name: SNOW/imu_09.csv, size: 297151, sha256: e41a21c1619fef348f9fb3955254d7c454e85ed3e3275c35bf9102077bf9a6fb}
    - {name: SNOW/imu_10.csv, size: 1038930, sha256: 832ffab4d06d7dc96f76bb0641ce597c7d5f5282ea9af2f16e4c0cc51cf1cb63}
    - {name: SNOW/imu_11.csv, size: 1140139, sha256: b164ca57d2f4aa17ab4ff1b5d40b55f3030e952ae35af7c75a08b3e26e46acdc}
    - {name: SNOW/imu_12.csv, size: 311610, sha256: 1a66531f0cf2b62e99c30af522598997d48b244a080548d6a06ace3ba16718f4}
    - {name: SNOW/imu_13.csv, size: 860545, sha256: a932d39eed40d936c7fdbde642e421ee031c325cca7ed47dddf0ca66add5321f}
    - {name: SNOW/imu_14.csv, size: 1064435, sha256: ccfca2d274ce9ca833d57393fed8a33d0fc7c7780db21af3ce60786e5c0b0139}
    - {name: SNOW/imu_15.csv, size: 1114152, sha256: af4eb22cf08d59c694d4a61c6de175c6b088c07574e65297d57519c973630367}
    - {name: SNOW/imu_16.csv, size: 561488, sha256: 8d562df97260f302596dbf0e58f3ad9698767a78127045035a2b3799791ddfc5}
    - {name: SNOW/imu_17.csv, size: 828037, sha256: ed4c9c703ce8451334f3700e3ba88b427e31af63af6d4849fcdf5bd2c56706a5}
    - {name: SNOW/imu_18.csv, size: 612856, sha256: 6c59fa4940f5b19627091326eb627ba258bc70f38b346000581b69da25217923}
    - {name: SNOW/imu_19.csv, size: 793628, sha256: 460a34a0e99fe3efe83631039a615f248721442b9e988b396ec15b1d866fce8b}
    - {name: SNOW/imu_20.csv, size: 597682, sha256: ffd301df946f92ccb4e499c83e43608c0d13750bf045a7317375db5c339e2241}
    - {name: SNOW/imu_21.csv, size: 649497, sha256: a58471d3f08cfc51649c290f399be19bd5682e5071794d67a03d1a770adc9566}
    - {name: SNOW/imu_22.csv, size: 742599, sha256: effb974a6bc892a38d1c12eec53ccfcc3ba819b157b55d479456dadb2909abad}
    - {name: SNOW/imu_23.csv, size: 524830, sha256: a3c3e660dffac286c9bbfc8a69e9936147c88eeb74fe0cc5104dbc5711477797}
    - {name: SNOW/imu_24.csv, size: 631219, sha256: 136deb4f94a30284cb27935bf9b51cfe53a1452d625926f08f866a2179d1f5b8}
    - {name: SNOW/imu_25.csv, size: 654433, sha256: 2256de68153146318ffc46838de813bee3402030ad42a2ba1c8f323322a92c29}
    - {name: SNOW/imu_26.csv, size: 850969, sha256: 94255171aad050408c63658402c310808644888d3e9d8f41062594afae20feb6}
    - {name: SNOW/pro_00.csv, size: 9218, sha256: 6bdb1bde819cfb3bf4b20dd420f9ad6ed0393ab104ad2310c260914bec8b926a}
    - {name: SNOW/pro_01.csv, size: 14272, sha256: d443c54d2a651c014ebc76f62c97bc33b7c8b1cb94b517c04645bfc3723c9735}
    - {name: SNOW/pro_02.csv, size: 16661, sha256: 2a4a1e637554956302e4ea039e7be7e20aa068faa2dd3b1456b9e95bd0817f9c}
    - {name: SNOW/pro_03.csv, size: 14371, sha256: 5f3fd5a94fc519cea7793a1a72aa9c96912b36fe096f4c1b819d2d311da338b4}
    - {name: SNOW/pro_04.csv, size: 9603, sha256: ebed98eaf96374c9b29187a3a844cd22fc2b04a801b6cb4071001baf86cf1f75}
    - {name: SNOW/pro_05.csv, size: 24169, sha256: efa89ca314842deaf861f8127565576c33ba2c764e1daa95b6d1f60b6e973584}
    - {name: SNOW/pro_06.csv, size: 42441, sha256: 26fc3c3afd30b0b613f6e2c62d0913bbd23e6d093b189e2bd691589e0c51a7f0}
    - {name: SNOW/pro_07.csv, size: 23012, sha256: eddb6836cbd741c6589ba7574758fe650744add2d1417aef6341fe647afef05b}
    - {name: SNOW/pro_08.csv, size: 9428, sha256: 919c38864c8922b96ef43493acdc9efac83a526927919742b9ff55e964fc7d83}
    - {name: SNOW/pro_09.csv, size: 10338, sha256: a8fb7637957e8b465c74401a03810fce68b06f192e14d12d6ba2a6fdc9b3c154}
    - {name: SNOW/pro_10.csv, size: 35521, sha256: f6771d5d04f4b1affe8204526d25adeaa0c98c7092155dc758212451ad3497f9}
    - {name: SNOW/pro_11.csv, size: 39099, sha256: c5e6d2628b637b745a01f466cdaa8aaa59f664e0acc09534d880e590113e8969}
    - {name: SNOW/pro_12.csv, size: 11694, sha256: 11556707baad5f3b813fb348e8d2e6b7bbfbd404bbb1f570057b620e6c14905f}
    - {name: SNOW/pro_13.csv, size: 28587, sha256: 372cea2aa1b5c7722b34a454729a73b3ec9eeb100b89ade3ed6d251156980dd5}
    - {name: SNOW/pro_14.csv, size: 37416, sha256: e524b07c1b6a6da7c48f6c75f5e227defb693001c4b0f499a27f63a92b268f9a}
    - {name: SNOW/pro_15.csv, size: 39819, sha256: d854519c572f0e6b5b0ff42710a33082ca2a676e2101e303047df9bc5a124e22}
    - {name: SNOW/pro_16.csv, size: 19708, sha256: 1424ed023e2bd0d4c4b645536f4916e36b017eb2e64dca5a6c7f073c83cecee7}
    - {name: SNOW/pro_17.csv, size: 29458, sha256: f2b2df4b46e6065df8023e80688b5595ed2c4648b2efa13733f1524a9bf47573}
    - {name: SNOW/pro_18.csv, size: 21668, sha256: d7178a37b026010b7315c958bca8974c618ea29c75e983eb0d160a6b1152cd88}
    - {name: SNOW/pro_19.csv, size: 27669, sha256: 632f6b47166e94709708bc86b86ed243943b0c7052d4563ed44dfc600c7ec250}
    - {name: SNOW/pro_20.csv, size: 21397, sha256: 26bd32b614b1bcc031ce3e928ee9fc209607a5474afe918a80493d467c1d48c5}
    - {name: SNOW/pro_21.csv, size: 23262, sha256: 7c3beb4e110d43bc1c8ff842e0a3b7cb3e755b99e35d4ef61ae1bfe47a7df2e6}
    - {name: SNOW/pro_22.csv, size: 26312, sha256: b30174108ae6897e4694c3e6a56dd9b97c003904be8832e0dcbffa6b0e2d2185}
    - {name: SNOW/pro_23.csv, size: 18592, sha256: 02555df0b1c306d90923cba19886bd273300d0ce9ebc432c119cbf77537e6423}
    - {name: SNOW/pro_24.csv, size: 22629, sha256: 78d17bedc9d0d3f9ef75a0a8e3d188fd946c8cdd7ba022f36e95c2cc19930c50}
    - {name: SNOW/pro_25.csv, size: 23320, sha256: 1e1b2203e4397a8a9dcd02552fa5ede4f07050723c426d9a24a673da424a9597}
    - {name: SNOW/pro_26.csv, size: 29509, sha256: 05cb515d4a8cf0dc1ccffe1ee2db9dbd950634c4ed5674691ac0ef9681415b4c}
