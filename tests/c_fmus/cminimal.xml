<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="cminimal"
  guid="{1332a1fd-239e-4806-b1b7-50249abbd9db}"
  description="Gain y = k*u and step counter n; exports only the mandatory FMI 2.0 CS functions (hand-written C FMU)"
  generationTool="cosim tests/c_fmus (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="cminimal"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="informational messages (only with debug logging on)"/>
    <Category name="logStatusDiscard" description="calls returning fmi2Discard"/>
    <Category name="logStatusError" description="calls returning fmi2Error"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"
        description="input signal u [1]">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed" initial="exact"
        description="gain k [1]">
      <Real unit="1" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"
        description="output signal y = k*u [1]">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="output" variability="discrete" initial="calculated"
        description="number of completed communication steps [1]">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="1" dependenciesKind="fixed"/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="1 2"/>
      <Unknown index="4" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
