# campaigns: member grids, the theta_1 bisection and the cross-run fits
list(APPEND CHUTE_CORE_SOURCES
  src/analysis/campaign.cpp
  src/analysis/cross_fits.cpp
)
