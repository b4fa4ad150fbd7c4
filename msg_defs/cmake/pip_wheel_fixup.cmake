# The PyPI ROS wheels export *__rosidl_generator_py targets whose include path points at the
# wheel build machine (/opt/python/...). Point them at this interpreter's headers instead.
# Include it after rosidl_generate_interfaces, which imports those targets. Harmless in a
# normal ROS install, where no such path appears. Shared by grasp_interfaces and the compat
# packages (compat/), so the work-around exists once.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_t IN LISTS _imported)
  if(_t MATCHES "__rosidl_generator_py$")
    get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(_inc AND "${_inc}" MATCHES "^/opt/python/")
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
        "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endif()
endforeach()
