<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="cfault"
  guid="{3c2f6a0e-9b7d-4e51-a8c4-5f1d2e7b90c6}"
  description="Integrator dx/dt = u that crashes, aborts, hangs or allocates without bound after t = fault_time (hand-written C FMU)"
  generationTool="cosim tests/c_fmus (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="cfault"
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
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="informational messages (only with debug logging on)"/>
    <Category name="logStatusDiscard" description="calls returning fmi2Discard"/>
    <Category name="logStatusError" description="calls returning fmi2Error"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"
        description="rate of change u = dx/dt [m/s]">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated"
        description="integrated state x [m]">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="2" causality="parameter" variability="fixed" initial="exact"
        description="initial value x(t0) [m]">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="fault_time" valueReference="3" causality="parameter" variability="fixed" initial="exact"
        description="the fault happens in the first step ending after this time [s]">
      <Real unit="s" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="0" causality="parameter" variability="fixed" initial="exact"
        description="fault: 0 none, 1 segmentation fault, 2 abort, 3 hang, 4 allocate without bound, 5 fmi2Terminate fails [1]">
      <Integer start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="3"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
