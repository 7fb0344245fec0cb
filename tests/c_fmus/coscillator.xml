<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="coscillator"
  guid="{be85faed-7c12-4ced-9074-4e996012da7f}"
  description="Mass-spring-damper m*der(v) = F - c*v - k*x, der(x) = v, RK4 with substeps of at most 1 ms (hand-written C FMU)"
  generationTool="cosim tests/c_fmus (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="coscillator"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="informational messages (only with debug logging on)"/>
    <Category name="logStatusDiscard" description="calls returning fmi2Discard"/>
    <Category name="logStatusError" description="calls returning fmi2Error"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="F" valueReference="0" causality="input" variability="continuous"
        description="external force F [N]">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated"
        description="position x [m]">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="2" causality="output" variability="continuous" initial="calculated"
        description="velocity v = der(x) [m/s]">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="m" valueReference="3" causality="parameter" variability="fixed" initial="exact"
        description="mass m [kg]">
      <Real unit="kg" start="1" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="k" valueReference="4" causality="parameter" variability="fixed" initial="exact"
        description="spring stiffness k [N/m]">
      <Real unit="N/m" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="c" valueReference="5" causality="parameter" variability="fixed" initial="exact"
        description="damping coefficient c [N.s/m]">
      <Real unit="N.s/m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="6" causality="parameter" variability="fixed" initial="exact"
        description="initial position x(t0) [m]; the initial velocity is 0 m/s">
      <Real unit="m" start="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="7"/>
      <Unknown index="3" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
