# fits of the profiles; campaigns: member grids, the theta_1 bisection, the cross-run fits
target_sources(chute_core PRIVATE fits.cpp campaign.cpp cross_fits.cpp campaign_report.cpp)
