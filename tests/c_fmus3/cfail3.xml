<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="cfail3"
  instantiationToken="{5b0c7f0e-3c1a-4f4e-9d7a-cf0a1f3e0003}"
  description="Integrator dx/dt = u whose fmi3DoStep fails on purpose from fault_time on (hand-written C FMU)"
  generationTool="cosim tests/c_fmus3 (hand-written C)"
  variableNamingConvention="flat">
  <CoSimulation
    modelIdentifier="cfail3"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true"
    canSerializeFMUState="false"
    canReturnEarlyAfterIntermediateUpdate="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="1" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Float64 name="u" valueReference="2" causality="input" variability="continuous" unit="m/s" start="0"
        description="rate of change u = dx/dt [m/s]"/>
    <Float64 name="x" valueReference="3" causality="output" variability="continuous" initial="exact" unit="m"
        start="0" description="integrated state x [m]"/>
    <Float64 name="fault_time" valueReference="4" causality="parameter" variability="fixed" unit="s" start="1"
        description="steps ending after this time fail [s]"/>
    <Float64 name="mode" valueReference="5" causality="parameter" variability="fixed" start="0"
        description="how a step fails: 0 never, 1 fmi3Discard, 2 fmi3Error (logged), 3 terminateSimulation after half the step, 4 earlyReturn after half the step [1]"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies=""/>
    <InitialUnknown valueReference="3" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
