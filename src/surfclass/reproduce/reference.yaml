# Published accuracies to compare reproductions against, per dataset.
# sets: the rows of the paper's table; representative: the feature set of each view on which
# stage 1 tunes the window length; authors_best: the original dataset authors' best accuracy,
# the paper's bolding threshold ("higher accuracy compared to the best result of the authors").
borealtc:
  table: Table IV
  source: "Kushnarev et al., energy features for surface classification, Table IV (paper chunk split)"
  sets: [set_1, set_2, set_3, set_4, set_5, set_6]
  representative: {pro: set_2, imu: set_6}
  authors_best: {accuracy: 0.9396, source: "BorealTC authors, CNN on IMU + pro, metrics/husky/CNN-1700-hamming.dat"}
  accuracy:
    set_1: {rnn: 0.9236, cnn: 0.9191, mamba: 0.9140, transformer: 0.8571}
    set_2: {rnn: 0.9235, cnn: 0.9183, mamba: 0.9180, transformer: 0.8547}
    set_3: {rnn: 0.8408, cnn: 0.8443, mamba: 0.8266, transformer: 0.7529}
    set_4: {rnn: 0.9435, cnn: 0.9587, mamba: 0.9548, transformer: 0.8997}
    set_5: {rnn: 0.9619, cnn: 0.9580, mamba: 0.9621, transformer: 0.9477}
    set_6: {rnn: 0.9564, cnn: 0.9678, mamba: 0.9463, transformer: 0.9233}
kedzierski-4w:
  table: Table II
  source: "Kushnarev et al., energy features for surface classification, Table II (paper chunk split)"
  sets: [set_1, set_2, set_3, set_4, set_5, set_6]
  representative: {imu: set_6}
  authors_best: {accuracy: 0.92, source: "Kędzierski et al. 2026, IMU + estimated power, 4W (as quoted in the paper)"}
  accuracy:
    set_1: {rnn: 0.8040, cnn: 0.8610, mamba: 0.7899, transformer: 0.6447}
    set_2: {rnn: 0.8107, cnn: 0.8428, mamba: 0.8101, transformer: 0.7112}
    set_3: {rnn: 0.8029, cnn: 0.8499, mamba: 0.8359, transformer: 0.7449}
    set_4: {rnn: 0.9733, cnn: 0.9808, mamba: 0.9832, transformer: 0.9858}
    set_5: {rnn: 0.9724, cnn: 0.9833, mamba: 0.9860, transformer: 0.9801}
    set_6: {rnn: 0.9868, cnn: 0.9774, mamba: 0.9843, transformer: 0.9679}
kedzierski-6w:
  table: Table III
  source: "Kushnarev et al., energy features for surface classification, Table III (paper chunk split)"
  sets: [set_1, set_2, set_3, set_4, set_5, set_6]
  representative: {imu: set_6}
  authors_best: {accuracy: 0.94, source: "Kędzierski et al. 2026, IMU + estimated power, 6W (as quoted in the paper)"}
  accuracy:
    set_1: {rnn: 0.9729, cnn: 0.9914, mamba: 0.9847, transformer: 0.9795}
    set_2: {rnn: 0.9730, cnn: 0.9910, mamba: 0.9784, transformer: 0.9789}
    set_3: {rnn: 0.9726, cnn: 0.9893, mamba: 0.9899, transformer: 0.9804}
    set_4: {rnn: 0.9777, cnn: 0.9952, mamba: 0.9949, transformer: 0.9807}
    set_5: {rnn: 0.9965, cnn: 0.9993, mamba: 0.9984, transformer: 0.9928}
    set_6: {rnn: 0.9933, cnn: 0.9907, mamba: 0.9977, transformer: 0.9958}
belyaev-kushnarev:
  table: Table I
  source: "Kushnarev et al., energy features for surface classification, Table I (paper chunk split)"
  sets: [kalman_set_1, kalman_set_2, kalman_set_3, set_1, set_2, set_3]
  representative: {main: kalman_set_2}
  authors_best: {accuracy: 0.91, source: "Belyaev & Kushnarev, Robotics 2025, 14(9), 130"}
  accuracy:
    kalman_set_1: {rnn: 0.9743, cnn: 0.9661, mamba: 0.9750, transformer: 0.9776}
    kalman_set_2: {rnn: 0.9797, cnn: 0.9746, mamba: 0.9777, transformer: 0.9779}
    kalman_set_3: {rnn: 0.9449, cnn: 0.9423, mamba: 0.9007, transformer: 0.9334}
    set_1: {rnn: 0.9644, cnn: 0.9692, mamba: 0.9709, transformer: 0.9764}
    set_2: {rnn: 0.9729, cnn: 0.9717, mamba: 0.9745, transformer: 0.9748}
    set_3: {rnn: 0.8955, cnn: 0.9324, mamba: 0.9422, transformer: 0.9008}
