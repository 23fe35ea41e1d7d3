# The rate filter (issue 17) on synthetic pose streams: the paper motion with pose noise of a
# known covariance, gaps, invalid poses, options.
planepose_test(test_rates SOURCES test_rates.cpp DEPS planepose::rates planepose::trajectory)
