# chute campaign ...: a client of chuted's /v1/campaigns routes (links cpp-httplib through remote.cmake)
list(APPEND CHUTE_CLIENT_SOURCES campaign_cmds.cpp)
