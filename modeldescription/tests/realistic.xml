<?xml version="1.0" encoding="UTF-8"?>
<!-- A hand-written description exercising every part the reader knows. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="hotbed.gas"
  guid="{8c4e810f-3df3-4a00-8276-176fa3c9f9e0}"
  description="Gas phase &amp; &quot;energy&quot; &lt;CFD&gt;"
  author="hotbed"
  version="0.1.0"
  copyright="(c) 2024"
  license="MIT OR Apache-2.0"
  generationTool="hotbed modeldescription"
  generationDateAndTime="2024-05-01T12:00:00Z"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="gas_me" completedIntegratorStepNotNeeded="true"/>
  <CoSimulation
    modelIdentifier="gas"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="gas.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="K">
      <BaseUnit K="1"/>
      <DisplayUnit name="degC" offset="-273.15"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="kg/(m3.s)">
      <BaseUnit kg="1" m="-3" s="-1"/>
    </Unit>
    <Unit name="mm">
      <BaseUnit m="1" factor="0.001"/>
      <DisplayUnit name="um" factor="1000"/>
    </Unit>
    <Unit name="-"/>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Temperature" description="absolute temperature">
      <Real quantity="ThermodynamicTemperature" unit="K" displayUnit="degC" min="0"/>
    </SimpleType>
    <SimpleType name="Regime">
      <Enumeration>
        <Item name="bubbling" value="1" description="bubbling bed"/>
        <Item name="slugging" value="2"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logAll" description="everything"/>
    <Category name="logError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1.5" tolerance="1e-6" stepSize="5e-5"/>
  <VendorAnnotations>
    <Tool name="hotbed"><grid nx="4" ny="1" nz="8"><cell/></grid></Tool>
  </VendorAnnotations>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" causality="independent">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="porosity[1]" valueReference="1" description="gas volume fraction"
        causality="input" variability="continuous" canHandleMultipleSetPerTimeInstant="false">
      <Real unit="-" min="0" max="1" start="1"/>
      <Annotations>
        <Tool name="hotbed"><field name="porosity" cell="0"/></Tool>
        <Tool name="other"/>
      </Annotations>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="T_gas[1]" valueReference="2" causality="output" initial="exact">
      <Real declaredType="Temperature" start="293.15" nominal="300" relativeQuantity="false"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="beta[1]" valueReference="3" causality="input">
      <Real unit="kg/(m3.s)" start="0" unbounded="true"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="nx" valueReference="0" causality="parameter" variability="fixed">
      <Integer start="4" min="1" max="1000000"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="energyCheck" valueReference="0" causality="parameter" variability="fixed">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="scene" valueReference="0" causality="parameter" variability="fixed"
        description="scene file">
      <String start="scenes/bubble&#9;tab.toml"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="regime" valueReference="1" causality="output" variability="discrete">
      <Enumeration declaredType="Regime" start="1"/>
    </ScalarVariable>
    <!-- index 9: local state, 10: its derivative -->
    <ScalarVariable name="h" valueReference="4" causality="local" initial="exact">
      <Real unit="mm" start="1e-300"/>
    </ScalarVariable>
    <ScalarVariable name="der(h)" valueReference="5" causality="local">
      <Real derivative="9" reinit="false" start="-1.7976931348623157e308"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="mass_balance" valueReference="6" causality="output" initial="calculated">
      <Real unit="-"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="2 4" dependenciesKind="dependent constant"/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="11"/>
    </Outputs>
    <Derivatives>
      <Unknown index="10" dependencies="9"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3" dependencies="" dependenciesKind=""/>
      <Unknown index="11"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
