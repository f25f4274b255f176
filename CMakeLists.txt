cmake_minimum_required(VERSION 3.18)
project(ocp_pinbridge LANGUAGES CXX)
# Placeholder: the Pinocchio/CasADi bridge extension is added here (see src/).
install(CODE "message(STATUS \"ocp: no compiled extension yet\")")
